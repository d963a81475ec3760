"""Worker processes that end when their parent dies.

A SIGKILL of `kedro run` gives its pool workers no chance to be told: without help they
stay alive with parent 1, each holding a MuJoCo scene or a decoder (about 170 MB). Every
pool of the project starts its workers with `die_with_parent` as (part of) the initializer:

    pool = ProcessPoolExecutor(2, mp_context=spawn_context(), initializer=die_with_parent)
    pool = spawn_context().Pool(2, initializer=guarded_initializer, initargs=(init, args))

Two mechanisms, so either suffices: on Linux the kernel sends the worker SIGKILL when the
parent exits (`PR_SET_PDEATHSIG`), and everywhere a daemon thread checks every half second
that the parent is still the one that started the worker and exits the worker if not.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import multiprocessing as mp
import os
import signal
import sys
import threading
from collections.abc import Callable
from typing import Any

PARENT_POLL_S = 0.5
_PR_SET_PDEATHSIG = 1
_guarded = False


def spawn_context() -> mp.context.SpawnContext:
    """Workers start fresh ("spawn"): forking a process that holds FFmpeg, EGL or OpenMP
    threads can deadlock the child."""
    return mp.get_context("spawn")


def _parent_death_signal() -> None:
    if not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):  # no libc prctl: the watchdog thread still covers it
        pass


def _watch_parent(parent_pid: int) -> None:
    stop = threading.Event()
    while not stop.wait(PARENT_POLL_S):
        if os.getppid() != parent_pid:
            os._exit(1)  # the parent is gone: no cleanup to wait for, nobody reads our results


def die_with_parent() -> None:
    """Call first in a worker process: it exits as soon as its parent process is gone."""
    global _guarded
    if _guarded:
        return
    _guarded = True
    parent = os.getppid()
    _parent_death_signal()
    if os.getppid() != parent:  # the parent died before the signal was armed
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(parent,), name="watch-parent", daemon=True).start()


def guarded_initializer(initializer: Callable[..., Any] | None = None, initargs: tuple = ()) -> None:
    """An initializer for pools that already have one: guard first, then run it."""
    die_with_parent()
    if initializer is not None:
        initializer(*initargs)
