"""Scripted play collection on several processes, the part every simulator's collector shares.

A collector gives three picklable module-level functions: `init(config)` builds the worker's
simulator (once per process), `record(job)` records one episode `(out_dir, index)` and returns
its outcome, `close()` frees the simulator. Workers are spawned (each opens its own EGL
context; forking one is unsafe) and end with this process, even when it is killed.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from cbet_pipeline.configs import config_from_params
from cbet_pipeline.processes import guarded_initializer, spawn_context
from cbet_pipeline.progress import progress as progress_bar
from cbet_pipeline.seeding import derived_seed


def episode_seed(base_seed: int, index: int) -> int:
    """A well-mixed 31-bit seed per episode, stable under changes of the episode count."""
    return derived_seed(base_seed, index, bits=31)


def collect_episodes(out_dir: str | Path, num_episodes: int, workers: int, config: Any,
                     init: Callable[[Any], None], record: Callable[[tuple[Path, int]], dict],
                     close: Callable[[], None], desc: str = "collect") -> tuple[list[dict], float]:  # fmt: skip
    """Record episodes 0..num_episodes-1 into `out_dir`: (their outcomes, in completion order; wall seconds)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    jobs = [(out_dir, i) for i in range(num_episodes)]
    start = time.perf_counter()
    results: list[dict] = []
    progress = progress_bar(total=len(jobs), desc=desc, unit="ep")
    if workers <= 1:
        init(config)
        try:
            for job in jobs:
                results.append(record(job))
                progress.update()
        finally:
            close()
    else:
        pool = spawn_context().Pool(workers, initializer=guarded_initializer, initargs=(init, (config,)))
        try:
            for result in pool.imap_unordered(record, jobs, chunksize=1):
                results.append(result)
                progress.update()
            # workers leave on their end-of-work sentinel; `with pool` would SIGTERM them, which
            # a simulator's own signal handler (SDL's) can swallow, hanging the join for ever
            pool.close()
        except BaseException:
            pool.terminate()
            raise
        finally:
            pool.join()
    progress.close()
    return results, time.perf_counter() - start


def collect_from_params(out_dir: Path, params: dict[str, Any], config_cls: type, agent_cls: type,
                        run: Callable[[Path, Any], Any]) -> Any:  # fmt: skip
    """A simulator's `collect(out_dir, params)`: its collect config from the `collect` parameters
    (the play agent's in their `agent` block, both strict), then `run(out_dir, config)`."""
    agent = config_from_params(agent_cls, params.get("agent", {}))
    config = config_from_params(config_cls, {k: v for k, v in params.items() if k != "agent"}, agent=agent)
    return run(out_dir, config)
