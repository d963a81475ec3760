"""Every worker pool ends its workers when the parent is killed (SIGKILL: no cleanup runs)."""

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from tests.conftest import PROJECT_ROOT

# Each script starts one of the project's real pools and keeps it busy for a long time; the
# library each worker maps once it is past its start-up and at work (the generic pool's:
# ctypes, which cbet_pipeline.processes loads; _posixsubprocess is built into Debian's Python).
WORKING = {"generic": b"_ctypes", "collect": b"mujoco", "ingest": b"libavformat", "rollout": b"mujoco"}
POOLS = {
    "generic": """
        from concurrent.futures import ProcessPoolExecutor
        import time
        from cbet_pipeline.processes import die_with_parent, spawn_context
        with ProcessPoolExecutor(2, mp_context=spawn_context(), initializer=die_with_parent) as pool:
            list(pool.map(time.sleep, [60, 60]))
    """,
    "collect": """
        from cbet_pipeline.envs.blockpush.collect import CollectConfig, collect_play_dataset
        collect_play_dataset(sys.argv[1], CollectConfig(num_episodes=400, workers=2, camera_size=32))
    """,
    "ingest": """
        from cbet_pipeline.data import IngestConfig, ingest_recordings
        from tests.conftest import write_synthetic_episode
        from pathlib import Path
        root = Path(sys.argv[1])
        for i in range(400):
            write_synthetic_episode(root, f"episode_{i:06d}", steps=40, seed=i)
        print("written", flush=True)
        while True:
            ingest_recordings(root, IngestConfig(workers=2))
    """,
    "rollout": """
        import numpy as np
        from cbet_pipeline.evaluation.goals import GoalSet
        from cbet_pipeline.envs.registry import dataset_description
        from cbet_pipeline.evaluation.rollout import run_rollouts
        from tests.evaluation.policies import RandomModePolicy
        BLOCKPUSH = dataset_description("blockpush")
        n = 4
        goals = GoalSet("validation", np.arange(n), [f"e{i}" for i in range(n)], np.arange(n),
                        np.zeros((n, 3, 16)), np.zeros((n, 2)), np.zeros(n), np.zeros((n, 16)))
        while True:
            run_rollouts(RandomModePolicy(), goals, BLOCKPUSH, rollouts_per_goal=1, max_steps=100000, workers=2, progress=False)
    """,
}


def _workers(pid: int) -> list[int]:
    """Child processes of `pid` that are pool workers (not multiprocessing's resource tracker)."""
    try:
        children = Path(f"/proc/{pid}/task/{pid}/children").read_text().split()
    except FileNotFoundError:
        return []
    workers = []
    for child in map(int, children):
        try:
            cmdline = Path(f"/proc/{child}/cmdline").read_bytes()
        except FileNotFoundError:
            continue
        if b"resource_tracker" not in cmdline:
            workers.append(child)
    return workers


def _working(pid: int, library: bytes) -> bool:
    try:
        return library in Path(f"/proc/{pid}/maps").read_bytes()
    except (FileNotFoundError, ProcessLookupError):
        return False


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except FileNotFoundError:
        return False
    return state != "Z"  # a zombie has ended; only its exit status is left


@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
@pytest.mark.parametrize("pool", list(POOLS))
def test_workers_end_when_the_parent_is_killed(pool, tmp_path):
    script = "import sys\n" + textwrap.dedent(POOLS[pool])
    proc = subprocess.Popen([sys.executable, "-c", script, str(tmp_path / "data")], cwd=PROJECT_ROOT,
                            env={**os.environ, "PYTHONPATH": str(PROJECT_ROOT)})  # fmt: skip
    try:
        deadline = time.monotonic() + 120
        while len(workers := _workers(proc.pid)) < 2 or not all(_working(w, WORKING[pool]) for w in workers):
            assert proc.poll() is None, f"the {pool} script ended early (exit {proc.returncode})"
            assert time.monotonic() < deadline, f"the {pool} pool did not start two workers"
            time.sleep(0.2)
        time.sleep(0.5)
        proc.send_signal(signal.SIGKILL)
        proc.wait(10)
        deadline = time.monotonic() + 5
        while any(_alive(w) for w in workers) and time.monotonic() < deadline:
            time.sleep(0.1)
        orphans = [w for w in workers if _alive(w)]
        assert not orphans, f"{pool}: workers {orphans} outlived their killed parent"
    finally:
        if proc.poll() is None:
            proc.kill()
        for w in _workers(proc.pid):
            os.kill(w, signal.SIGKILL)
