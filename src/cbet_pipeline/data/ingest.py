"""Validate raw play recordings and turn them into the steps and episodes tables."""

from __future__ import annotations

import json
import time
from collections import Counter
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pyarrow as pa

from cbet_pipeline.configs import is_finite_number
from cbet_pipeline.data.foreign.base import ImportedEpisodes
from cbet_pipeline.data.tables import TRAIN, VALIDATION, assign_split, fixed_size_list
from cbet_pipeline.processes import die_with_parent, spawn_context
from cbet_pipeline.progress import progress as progress_bar
from cbet_pipeline.recording import DatasetFileError, RecordingError, list_episode_dirs, read_episode


@dataclass(frozen=True)
class IngestConfig:
    validation_fraction: float = 0.1
    split_seed: int = 0
    skip_bad_episodes: bool = False  # False: the first bad episode stops the ingest
    required_cameras: tuple[str, ...] = ()
    workers: int = 2
    # Folders outside the dataset that its symlinks may point into (the dataset itself and
    # its DVC cache are always allowed): for a dataset that really spans folders.
    allowed_roots: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not 0 <= self.validation_fraction < 1:
            raise ValueError(
                f"IngestConfig.validation_fraction must lie in [0, 1), got {self.validation_fraction}"
            )
        if self.workers < 1:
            raise ValueError(f"IngestConfig.workers must be at least 1, got {self.workers}")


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


def _read_numeric(job: tuple[str, tuple[str, ...], str, tuple[str, ...]]) -> dict:
    """Worker: validate one episode fully (videos decoded) and return its numeric part and
    the camera files it decoded, which are what the steps table will reference."""
    path, required, dataset_root, allowed_roots = job
    try:
        ep = read_episode(
            path,
            load_frames=False,
            required_cameras=list(required),
            dataset_root=dataset_root,
            allowed_roots=allowed_roots,
        )
    except RecordingError as err:
        return {"path": path, "error": err.problem}
    except Exception as err:  # noqa: BLE001 - a reader bug must still name the episode (and be skippable)
        return {"path": path, "error": f"unexpected {type(err).__name__} while reading: {err}"}
    return {
        "path": path,
        "metadata": ep.metadata,
        "camera_files": ep.camera_files,
        "timestamp": ep.timestamp,
        "state": ep.state,
        "action": ep.action,
    }


def ingest_recordings(raw_root: str | Path, config: IngestConfig) -> IngestResult:
    """Read every episode under `raw_root` and build the tables (nothing is written here).

    Raises RecordingError naming the episode on the first bad one, unless
    `config.skip_bad_episodes`, in which case bad episodes (including those that disagree
    with the majority on state/action sizes or cameras) are left out and reported.
    """
    start = time.perf_counter()
    raw_root = Path(raw_root)
    dirs = list_episode_dirs(raw_root)
    if not dirs:
        raise DatasetFileError(raw_root, "no episode folders found")
    allowed = tuple(str(r) for r in config.allowed_roots)
    jobs = [(str(d), tuple(config.required_cameras), str(raw_root), allowed) for d in dirs]
    results: list[dict] = []
    progress = progress_bar(total=len(jobs), desc="ingest", unit="ep")
    if config.workers > 1 and len(jobs) > 1:
        with ProcessPoolExecutor(
            config.workers, mp_context=spawn_context(), initializer=die_with_parent
        ) as pool:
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
        raise RecordingError(raw_root / bad[0]["episode"], bad[0]["problem"])
    good = [r for r in results if "error" not in r]
    if not good:
        raise RecordingError(raw_root, f"all {len(results)} episodes are bad: {bad[:3]} ...")
    return _tables_of_valid(good, bad, [str(d) for d in dirs], config, start)


def ingest_imported(imported: ImportedEpisodes, config: IngestConfig) -> IngestResult:
    """The tables of episodes an importer read and validated (`data.foreign`); the same checks
    across episodes as for raw recordings, and nothing written here either."""
    start = time.perf_counter()
    if not imported.episodes:
        raise DatasetFileError(imported.source, f"no episodes in this {imported.format} source")
    names = [Path(e["path"]).name for e in imported.episodes]
    if len(set(names)) != len(names):
        twice = next(n for n in names if names.count(n) > 1)
        raise DatasetFileError(imported.source, f"episode name {twice!r} appears twice")
    return _tables_of_valid(
        list(imported.episodes), [], [e["path"] for e in imported.episodes], config, start
    )


def _tables_of_valid(good: list[dict], bad: list[dict], order_of: list[str], config: IngestConfig,
                     start: float) -> IngestResult:  # fmt: skip
    """Drop (or refuse) the episodes that disagree with the others, then build the tables."""
    odd = find_odd_episodes(good)
    if odd and not config.skip_bad_episodes:
        path, problem = next(iter(odd.items()))
        raise RecordingError(path, problem)
    bad = bad + [{"episode": Path(path).name, "problem": problem} for path, problem in odd.items()]
    good = [r for r in good if r["path"] not in odd]
    order = {Path(p).name: i for i, p in enumerate(order_of)}
    bad.sort(key=lambda b: order[b["episode"]])
    steps, episodes = build_tables(good, config)
    return IngestResult(steps, episodes, bad, time.perf_counter() - start)


def _camera_names(episode: dict) -> tuple[str, ...]:
    return tuple(sorted(c["name"] for c in episode["metadata"]["cameras"]))  # order does not matter


SHARED_PROPERTIES: dict[str, Callable[[dict], object]] = {
    "state size": lambda e: int(e["state"].shape[1]),
    "action size": lambda e: int(e["action"].shape[1]),
    "cameras": _camera_names,
}


def find_odd_episodes(episodes: list[dict]) -> dict[str, str]:
    """Episodes that disagree with the others on a property every episode must share: path -> problem.

    The reference for each property is what most episodes have (ties: the first episode's),
    so one odd episode is blamed wherever it sorts, episode 0 included.
    """
    odd: dict[str, str] = {}
    for what, value_of in SHARED_PROPERTIES.items():
        values = [value_of(e) for e in episodes]
        reference, votes = Counter(values).most_common(1)[0]  # equal counts: first seen wins
        example = Path(episodes[values.index(reference)]["path"]).name
        for episode, value in zip(episodes, values):
            if value != reference and episode["path"] not in odd:
                odd[episode["path"]] = (
                    f"{what} {_show(value)} differs from {_show(reference)}, that of {votes} of "
                    f"{len(episodes)} valid episodes (e.g. {example})"
                )
    order = {e["path"]: i for i, e in enumerate(episodes)}
    return dict(sorted(odd.items(), key=lambda item: order[item[0]]))  # in episode order


def _show(value: object) -> str:
    return str(list(value)) if isinstance(value, tuple) else str(value)


def build_tables(episodes: list[dict], config: IngestConfig) -> tuple[pa.Table, pa.Table]:
    """The steps and episodes tables of validated episodes (worker results, in episode order)."""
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
    for camera in [c["name"] for c in episodes[0]["metadata"]["cameras"]]:
        # each episode's own file, the one its worker decoded: metadata may name any file
        files = [e["camera_files"].get(camera) for e in episodes]
        if None in files:
            raise RecordingError(
                episodes[files.index(None)]["path"],
                f"camera {camera!r} was not decoded, so it cannot be referenced",
            )
        # an import says where its videos are (LeRobot: files shared by episodes, at an offset)
        refs = [
            e["camera_refs"][camera] if "camera_refs" in e else f"{n}/{f}"
            for e, n, f in zip(episodes, names, files)
        ]
        columns[f"{camera}_video"] = pa.array(
            np.repeat(np.array(refs, dtype=object), lengths), pa.string()
        ).dictionary_encode()
        if any("camera_offsets" in e for e in episodes):
            offsets = np.repeat([e.get("camera_offsets", {}).get(camera, 0) for e in episodes], lengths)
            columns[f"{camera}_frame"] = pa.array((offsets + frame_index).astype(np.int32))
    steps = pa.table(columns)

    metas = [e["metadata"] for e in episodes]
    extras = [m.get("extra") or {} for m in metas]
    outcome = [x.get("outcome") or {} for x in extras]
    splits = [_pinned_split(e, x) or assign_split(n, config.validation_fraction, config.split_seed)
              for e, x, n in zip(episodes, extras, names)]  # fmt: skip
    optional = {"label": _labels(episodes, extras)} if any("label" in x for x in extras) else {}
    episodes_table = pa.table(
        {
            "episode_index": pa.array(np.arange(len(episodes), dtype=np.int32)),
            "episode_name": pa.array(names),
            "first_row": pa.array(first_row),
            "length": pa.array(lengths.astype(np.int32)),
            "split": pa.array(splits),
            "source": pa.array([str(m.get("source", "unknown")) for m in metas]),
            "env_id": pa.array([str(m["env_id"]) for m in metas]),
            "seed": pa.array([m.get("seed") for m in metas], pa.int64()),
            "fps": pa.array([float(m["fps"]) for m in metas]),
            "mode": pa.array([int(x.get("mode", -1)) for x in extras], pa.int32()),
            "mode_name": pa.array([str(x.get("mode_name", "")) for x in extras]),
            "score": pa.array([float(np.nan if o.get("score") is None else o["score"]) for o in outcome]),
            "tasks_attempted": pa.array(
                [_str_list(x.get("tasks_attempted")) for x in extras], pa.list_(pa.string())
            ),
            "tasks_completed": pa.array(
                [_str_list(x.get("tasks_completed")) for x in extras], pa.list_(pa.string())
            ),
            **optional,
            "metadata_json": pa.array([json.dumps(m, sort_keys=True) for m in metas]),
        }
    )
    return steps, episodes_table


def _str_list(value: object) -> list[str]:
    return [str(v) for v in value] if isinstance(value, list) else []


def _pinned_split(episode: dict, extra: dict) -> str | None:
    """A recorder may pin an episode to a split (kitchen: held-out task combinations go to validation)."""
    split = extra.get("split")
    if split is None:
        return None
    if split not in (TRAIN, VALIDATION):
        raise RecordingError(
            episode["path"], f"metadata extra.split is {split!r}; it must be {TRAIN!r} or {VALIDATION!r}"
        )
    return str(split)


def _labels(episodes: list[dict], extras: list[dict]) -> pa.FixedSizeListArray:
    """Each episode's label vector (metadata extra.label; kitchen: its completed tasks, multi-hot),
    all of one length: what a label-conditioned policy is conditioned on."""
    for episode, x in zip(episodes, extras):
        label = x.get("label")
        if not (isinstance(label, list) and label and all(is_finite_number(v) for v in label)):
            raise RecordingError(episode["path"], f"metadata extra.label must be a non-empty list of finite numbers "
                                                  f"(every episode's, once one has it), got {label!r}")  # fmt: skip
    reference, votes = Counter(len(x["label"]) for x in extras).most_common(1)[0]
    for episode, x in zip(episodes, extras):
        if len(x["label"]) != reference:
            raise RecordingError(episode["path"], f"metadata extra.label has {len(x['label'])} values, "
                                                  f"{votes} of {len(extras)} episodes have {reference}")  # fmt: skip
    return fixed_size_list(np.array([x["label"] for x in extras], dtype=np.float32))
