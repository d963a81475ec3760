"""SIGTERM, SIGINT and SIGHUP end this process's MLflow runs as KILLED, then act as before."""

from __future__ import annotations

import logging
import os
import signal
import threading
from collections.abc import Iterable
from types import FrameType
from typing import Any

from mlflow.tracking import MlflowClient

from cbet_pipeline.tracking.runs import KILLED, end_runs

log = logging.getLogger(__name__)


class EndRunsOnSignal:
    """While installed, SIGTERM, SIGINT and SIGHUP end this process's MLflow runs as KILLED,
    then act as they did before: SIGINT raises KeyboardInterrupt, a default SIGTERM or SIGHUP
    kills the process (so it reports death by that signal), a Python handler is called.

    Without it, SIGTERM kills Python with no cleanup and leaves the run RUNNING, and SIGINT
    lets MLflow's exit hook end only the innermost run, as FINISHED. A signal ignored when
    installing (`nohup` ignores SIGHUP) stays ignored. Handlers can only be installed from the
    main thread; elsewhere `install` does nothing.
    """

    SIGNALS = (signal.SIGTERM, signal.SIGINT, signal.SIGHUP)

    def __init__(self, run_ids: Iterable[str] = (), client: MlflowClient | None = None):
        self.run_ids = list(run_ids)
        self.client = client
        self._previous: dict[int, Any] = {}
        self._pid = os.getpid()

    def install(self) -> EndRunsOnSignal:
        if self._previous or threading.current_thread() is not threading.main_thread():
            return self  # installed already, or signal handlers cannot be set from here
        self._pid = os.getpid()
        for signum in self.SIGNALS:
            previous = signal.getsignal(signum)
            if previous is signal.SIG_IGN:
                continue
            self._previous[signum] = previous
            signal.signal(signum, self._on_signal)
        return self

    def restore(self) -> None:
        """Put back the handlers found at `install`."""
        for signum, previous in self._previous.items():
            signal.signal(signum, signal.SIG_DFL if previous is None else previous)
        self._previous.clear()

    def __enter__(self) -> EndRunsOnSignal:
        return self.install()

    def __exit__(self, *exc_info: object) -> None:
        self.restore()

    def _on_signal(self, signum: int, frame: FrameType | None) -> None:
        previous = self._previous.get(signum, signal.SIG_DFL)
        self.restore()  # a second signal acts at once, as it would have without us
        if os.getpid() == self._pid:  # a forked child inherits the handler, not the runs
            try:
                ended = end_runs(KILLED, self.run_ids, self.client)
                log.warning("%s: MLflow run(s) %s ended as KILLED", signal.Signals(signum).name, ended)
            except Exception:  # the store may be unreachable or locked: the process must still stop
                log.exception("could not mark the MLflow runs KILLED")
        if callable(previous):
            previous(signum, frame)  # Python's SIGINT handler raises KeyboardInterrupt
        elif signum == signal.SIGINT:
            raise KeyboardInterrupt
        else:
            signal.signal(signum, signal.SIG_DFL)
            os.kill(os.getpid(), signum)
