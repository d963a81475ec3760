"""Validate raw play recordings and turn them into the steps and episodes tables."""

from __future__ import annotations

import json
import multiprocessing as mp
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pyarrow as pa

from cbet_pipeline.data.tables import assign_split, fixed_size_list
from cbet_pipeline.progress import progress as progress_bar
from cbet_pipeline.recording import RecordingError, list_episode_dirs, read_episode


@dataclass(frozen=True)
class IngestConfig:
    validation_fraction: float = 0.1
    split_seed: int = 0
    skip_bad_episodes: bool = False  # False: the first bad episode stops the ingest
    required_cameras: tuple[str, ...] = ()
    workers: int = 2
    steps_row_group_size: int = 65536


@dataclass
class IngestResult:
    steps: pa.Table
    episodes: pa.Table
    bad_episodes: list[dict] = field(default_factory=list)
    wall_s: float = 0.0

    @property
    def frames(self) -> int:
        return self.steps.num_rows

    def metrics(self) -> dict[str, float]:
        splits = self.episodes.column("split").to_pylist()
        return {
            "episodes": float(self.episodes.num_rows),
            "frames": float(self.frames),
            "bad_episodes": float(len(self.bad_episodes)),
            "train_episodes": float(splits.count("train")),
            "validation_episodes": float(splits.count("validation")),
            "wall_s": self.wall_s,
            "frames_per_s": self.frames / self.wall_s if self.wall_s > 0 else float("nan"),
        }


def _read_numeric(args: tuple[str, tuple[str, ...]]) -> dict:
    """Worker: validate one episode fully (videos decoded) and return its numeric part."""
    path, required = args
    try:
        ep = read_episode(path, load_frames=False, required_cameras=list(required))
    except RecordingError as err:
        return {"path": path, "error": err.problem}
    return {
        "path": path,
        "metadata": ep.metadata,
        "timestamp": ep.timestamp,
        "state": ep.state,
        "action": ep.action,
    }


def ingest_recordings(raw_root: str | Path, config: IngestConfig) -> IngestResult:
    """Read every episode under `raw_root` and build the tables (nothing is written here).

    Raises RecordingError naming the episode on the first bad one, unless
    `config.skip_bad_episodes`, in which case bad episodes are left out and reported.
    """
    start = time.perf_counter()
    raw_root = Path(raw_root)
    dirs = list_episode_dirs(raw_root)
    if not dirs:
        raise RecordingError(raw_root, "no episode folders found")
    jobs = [(str(d), tuple(config.required_cameras)) for d in dirs]
    results: list[dict] = []
    progress = progress_bar(total=len(jobs), desc="ingest", unit="ep")
    if config.workers > 1 and len(jobs) > 1:
        # spawn: forking a process that holds FFmpeg or EGL threads can deadlock the child
        with ProcessPoolExecutor(config.workers, mp_context=mp.get_context("spawn")) as pool:
            for result in pool.map(_read_numeric, jobs, chunksize=4):
                results.append(result)
                progress.update()
                if "error" in result and not config.skip_bad_episodes:
                    pool.shutdown(wait=True, cancel_futures=True)  # stop at the first bad one
                    break
    else:
        for job in jobs:
            results.append(_read_numeric(job))
            progress.update()
            if "error" in results[-1] and not config.skip_bad_episodes:
                break
    progress.close()

    bad = [{"episode": Path(r["path"]).name, "problem": r["error"]} for r in results if "error" in r]
    if bad and not config.skip_bad_episodes:
        raise RecordingError(Path(raw_root) / bad[0]["episode"], bad[0]["problem"])
    good = [r for r in results if "error" not in r]
    if not good:
        raise RecordingError(raw_root, f"all {len(results)} episodes are bad: {bad[:3]} ...")
    _check_consistent(good)
    steps, episodes = build_tables(good, config)
    return IngestResult(steps, episodes, bad, time.perf_counter() - start)


def _check_consistent(episodes: list[dict]) -> None:
    """Every episode of one dataset must share state/action sizes and camera names."""
    ref = episodes[0]
    ref_shape = (ref["state"].shape[1], ref["action"].shape[1])
    ref_cams = [c["name"] for c in ref["metadata"]["cameras"]]
    for ep in episodes[1:]:
        shape = (ep["state"].shape[1], ep["action"].shape[1])
        if shape != ref_shape:
            raise RecordingError(
                ep["path"], f"state/action sizes {shape} differ from {ref_shape} of {Path(ref['path']).name}"
            )
        cams = [c["name"] for c in ep["metadata"]["cameras"]]
        if cams != ref_cams:
            raise RecordingError(ep["path"], f"cameras {cams} differ from {ref_cams} of {Path(ref['path']).name}")


def build_tables(episodes: list[dict], config: IngestConfig) -> tuple[pa.Table, pa.Table]:
    lengths = np.array([len(e["timestamp"]) for e in episodes], dtype=np.int64)
    first_row = np.concatenate([[0], np.cumsum(lengths)[:-1]])
    episode_index = np.repeat(np.arange(len(episodes), dtype=np.int32), lengths)
    frame_index = np.concatenate([np.arange(n, dtype=np.int32) for n in lengths])
    names = [Path(e["path"]).name for e in episodes]
    columns: dict[str, pa.Array] = {
        "episode_index": pa.array(episode_index),
        "frame_index": pa.array(frame_index),
        "timestamp": pa.array(np.concatenate([e["timestamp"] for e in episodes])),
        "state": fixed_size_list(np.concatenate([e["state"] for e in episodes])),
        "action": fixed_size_list(np.concatenate([e["action"] for e in episodes])),
    }
    for cam in episodes[0]["metadata"]["cameras"]:
        refs = np.repeat(np.array([f"{n}/{cam['file']}" for n in names], dtype=object), lengths)
        columns[f"{cam['name']}_video"] = pa.array(refs, pa.string()).dictionary_encode()
    steps = pa.table(columns)

    metas = [e["metadata"] for e in episodes]
    extras = [m.get("extra") or {} for m in metas]
    outcome = [x.get("outcome") or {} for x in extras]
    episodes_table = pa.table(
        {
            "episode_index": pa.array(np.arange(len(episodes), dtype=np.int32)),
            "episode_name": pa.array(names),
            "first_row": pa.array(first_row),
            "length": pa.array(lengths.astype(np.int32)),
            "split": pa.array([assign_split(n, config.validation_fraction, config.split_seed) for n in names]),
            "source": pa.array([str(m.get("source", "unknown")) for m in metas]),
            "env_id": pa.array([str(m["env_id"]) for m in metas]),
            "seed": pa.array([m.get("seed") for m in metas], pa.int64()),
            "fps": pa.array([float(m["fps"]) for m in metas]),
            "mode": pa.array([int(x.get("mode", -1)) for x in extras], pa.int32()),
            "mode_name": pa.array([str(x.get("mode_name", "")) for x in extras]),
            "score": pa.array([float(o.get("score", np.nan)) for o in outcome]),
            "metadata_json": pa.array([json.dumps(m, sort_keys=True) for m in metas]),
        }
    )
    return steps, episodes_table
