"""Which process opened a run, and marking KILLED the runs whose process is gone.

A run is tagged with the host, pid and start time of the process that opened it; a RUNNING
run of this host whose process no longer runs was killed (SIGKILL, power loss)."""

from __future__ import annotations

import os
import socket
from collections.abc import Iterable

import psutil
from mlflow.entities import Run
from mlflow.tracking import MlflowClient

from cbet_pipeline.tracking.runs import KILLED, running_runs, with_running_children

HOST_TAG = "cbet.host"
PID_TAG = "cbet.pid"
PROCESS_START_TAG = "cbet.process_start"  # with the pid, tells a reused pid from the original process


def process_start(pid: int) -> str | None:
    """When process `pid` started (seconds since the epoch, to the kernel's clock tick), or None
    where it cannot be told: with the pid, it tells a reused pid from the original process."""
    try:
        return f"{psutil.Process(pid).create_time():.2f}"
    except (psutil.NoSuchProcess, psutil.AccessDenied, ValueError):
        return None


def process_tags(pid: int | None = None) -> dict[str, str]:
    """The tags naming the process `pid` (this one by default) on this host."""
    pid = os.getpid() if pid is None else pid
    tags = {HOST_TAG: socket.gethostname(), PID_TAG: str(pid)}
    if (start := process_start(pid)) is not None:
        tags[PROCESS_START_TAG] = start
    return tags


def process_is_running(pid: int, start: str | None = None) -> bool:
    """Whether process `pid` of this host runs (a zombie does not) and, when `start` is
    given and can be checked, is the process that started then rather than a reuse of its pid."""
    if pid <= 0:
        return False
    try:
        if psutil.Process(pid).status() in (psutil.STATUS_ZOMBIE, psutil.STATUS_DEAD):
            return False
    except psutil.NoSuchProcess:
        return False
    except psutil.AccessDenied:
        pass  # alive, another user's
    now = process_start(pid)
    return start is None or now is None or now == start


def _is_stale(run: Run, host: str) -> bool:
    tags = run.data.tags
    if tags.get(HOST_TAG) != host:
        return False  # another host's processes cannot be checked from here
    try:
        pid = int(tags[PID_TAG])
    except (KeyError, ValueError):
        return False
    return not process_is_running(pid, tags.get(PROCESS_START_TAG))


def mark_stale_runs_killed(
    experiment_ids: str | Iterable[str], client: MlflowClient | None = None, host: str | None = None
) -> list[str]:
    """Mark KILLED the RUNNING runs of these experiments that a process of this host opened
    and that process is gone, with the runs nested under them; returns their ids.

    Runs of other hosts, of live processes, and untagged runs are left alone."""
    client = client or MlflowClient()
    host = host or socket.gethostname()
    experiment_ids = [experiment_ids] if isinstance(experiment_ids, str) else list(experiment_ids)
    running = running_runs(client, experiment_ids)
    stale = {r.info.run_id for r in running if _is_stale(r, host)}
    stale = with_running_children([r for r in running if HOST_TAG not in r.data.tags], stale)
    for run_id in sorted(stale):
        client.set_terminated(run_id, KILLED)
    return sorted(stale)
