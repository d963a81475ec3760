"""Scripted play collection on several processes, the part every simulator's collector shares.

A simulator's collector gives two picklable module-level functions: `make_env(config)` builds
a worker's simulator (once per process; anything with a `close()`), and `record(env,
episode_dir, seed, config)` records one episode and returns its outcome. Workers are spawned
(each opens its own EGL context; forking one is unsafe) and end with this process, even when
it is killed.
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


RecordEpisode = Callable[[Any, Path, int, Any], dict]

# this worker process's (simulator, config, record): built once by `_init_worker`
_worker: tuple[Any, Any, RecordEpisode] | None = None


def _init_worker(make_env: Callable[[Any], Any], record: RecordEpisode, config: Any) -> None:
    global _worker
    _worker = (make_env(config), config, record)


def _record_one(job: tuple[Path, int]) -> dict:
    out_dir, index = job
    assert _worker is not None, "the worker was not initialised"
    env, config, record = _worker
    return record(env, out_dir / f"episode_{index:06d}", episode_seed(config.seed, index), config)


def _close_worker() -> None:
    global _worker
    if _worker is not None:
        _worker[0].close()
        _worker = None


def collect_episodes(out_dir: str | Path, config: Any, make_env: Callable[[Any], Any], record: RecordEpisode,
                     desc: str = "collect") -> tuple[list[dict], float]:  # fmt: skip
    """Record episodes 0..config.num_episodes-1 into `out_dir` on `config.workers` processes, each
    from `episode_seed(config.seed, index)`: (their outcomes, in completion order; wall seconds)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    jobs = [(out_dir, i) for i in range(config.num_episodes)]
    start = time.perf_counter()
    results: list[dict] = []
    progress = progress_bar(total=len(jobs), desc=desc, unit="ep")
    initargs = (make_env, record, config)
    if config.workers <= 1:
        _init_worker(*initargs)
        try:
            for job in jobs:
                results.append(_record_one(job))
                progress.update()
        finally:
            _close_worker()
    else:
        pool = spawn_context().Pool(
            config.workers, initializer=guarded_initializer, initargs=(_init_worker, initargs)
        )
        try:
            for result in pool.imap_unordered(_record_one, jobs, chunksize=1):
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
