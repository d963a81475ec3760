"""The collectors' shared worker pool: it ends when the work is done, whatever the workers' simulators do with signals."""

from __future__ import annotations

import signal
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

from cbet_pipeline.envs.collection import collect_episodes, episode_seed


@dataclass(frozen=True)
class _Config:
    num_episodes: int = 8
    workers: int = 4
    seed: int = 0


class _EnvIgnoringSigterm:
    def __init__(self, config: _Config):
        # as good as SDL's handler, which pygame installs: SIGTERM becomes an event nobody reads
        signal.signal(signal.SIGTERM, signal.SIG_IGN)

    def close(self) -> None:
        pass


def _record(env: _EnvIgnoringSigterm, episode_dir: Path, seed: int, config: _Config) -> dict:
    episode_dir.mkdir()
    return {"index": int(episode_dir.name.split("_")[1]), "seed": seed}


def test_a_pool_of_workers_that_ignore_sigterm_still_finishes(tmp_path):
    """Ending the pool with SIGTERM (`with pool`) hung the fork's collect stage whenever a worker
    had not yet taken its end-of-work sentinel (a race: most runs got away with it)."""
    with ThreadPoolExecutor(1) as runner:
        done = runner.submit(collect_episodes, tmp_path, _Config(), _EnvIgnoringSigterm, _record)
        results, _ = done.result(timeout=120)  # a worker that waits for SIGTERM waits here for ever
    assert sorted(r["index"] for r in results) == list(range(8))
    assert all(r["seed"] == episode_seed(0, r["index"]) for r in results)
    assert sorted(p.name for p in tmp_path.iterdir()) == [f"episode_{i:06d}" for i in range(8)]
