"""The collectors' shared worker pool: it ends when the work is done, whatever the workers' simulators do with signals."""

from __future__ import annotations

import signal
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from cbet_pipeline.envs.collection import collect_episodes


def _init_ignoring_sigterm(config: dict) -> None:
    # as good as SDL's handler, which pygame installs: SIGTERM becomes an event nobody reads
    signal.signal(signal.SIGTERM, signal.SIG_IGN)


def _record(job: tuple[Path, int]) -> dict:
    out_dir, index = job
    (out_dir / f"episode_{index:06d}").mkdir()
    return {"index": index}


def _close() -> None:
    pass


def test_a_pool_of_workers_that_ignore_sigterm_still_finishes(tmp_path):
    """Ending the pool with SIGTERM (`with pool`) hung the fork's collect stage whenever a worker
    had not yet taken its end-of-work sentinel (a race: most runs got away with it)."""
    with ThreadPoolExecutor(1) as runner:
        done = runner.submit(collect_episodes, tmp_path, 8, 4, {}, _init_ignoring_sigterm, _record, _close)
        results, _ = done.result(timeout=120)  # a worker that waits for SIGTERM waits here for ever
    assert sorted(r["index"] for r in results) == list(range(8))
    assert sorted(p.name for p in tmp_path.iterdir()) == [f"episode_{i:06d}" for i in range(8)]
