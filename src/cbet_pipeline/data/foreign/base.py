"""What every importer returns: episodes in the table builder's form, and where they came from."""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa

from cbet_pipeline.configs import is_finite_number
from cbet_pipeline.recording import DatasetFileError, RecordingError, link_roots

SEED_RANGE = (0, 2**63 - 1)  # the episodes table stores seeds as int64
SAVED_FIELDS = {"episode_name": str, "env_id": str, "source": str, "extra": dict, "fps": (int, float)}


def is_positive_number(value: object) -> bool:
    """A finite real number above 0, not a bool or a string: what an fps must be."""
    return is_finite_number(value) and value > 0


def saved_metadata(text: object, where: str | Path, what: str) -> dict[str, Any]:
    """Our metadata that an export left beside a foreign format's own (`cbet_metadata`, JSON),
    checked: a JSON object whose known fields have their types, and an episode name that is a
    plain non-empty file name. None or "" is no saved metadata."""
    if text is None or text == "":
        return {}
    try:
        saved = json.loads(text) if isinstance(text, str | bytes) else None
    except (ValueError, RecursionError) as err:
        raise RecordingError(where, f"{what}: cbet_metadata is not JSON ({str(err)[:200]})") from None
    if not isinstance(saved, dict):
        raise RecordingError(
            where,
            f"{what}: cbet_metadata must be a JSON object, got {type(saved if text else text).__name__}",
        )
    for name, kind in SAVED_FIELDS.items():
        if name in saved and (not isinstance(saved[name], kind) or isinstance(saved[name], bool)):
            raise RecordingError(where, f"{what}: cbet_metadata.{name} has the wrong type ({saved[name]!r})")
    name = saved.get("episode_name")
    if name is not None and (not name or name in (".", "..") or "/" in name or "\\" in name):
        raise RecordingError(where, f"{what}: cbet_metadata.episode_name {name!r} is not a file name")
    return saved


@dataclass(frozen=True)
class ImportedVideo:
    """Where one camera's frames of an imported episode are: frames `first_frame` to
    `first_frame + T - 1` of `file` (relative to the source's root)."""

    camera: str
    file: str
    first_frame: int
    width: int
    height: int
    codec: str = ""
    lossless: bool = False


@dataclass
class ImportedEpisodes:
    """Episodes read from another format (`format`) at `source`, every one validated.

    Each episode is a dict of `path` (a name under the source that errors can point to),
    `metadata` (as a raw recording's metadata.json would hold it), `camera_files`,
    `timestamp` [T] float64, `state` [T, S] float32 and `action` [T, A] float32; with cameras,
    also `camera_refs` (camera -> its video file, relative to `source`) and `camera_offsets`
    (camera -> the number of the episode's first frame in that file).
    """

    source: Path
    format: str
    episodes: list[dict[str, Any]] = field(default_factory=list)

    def mapped(self, convert: Callable[[str, dict[str, Any]], dict[str, Any]] | None) -> ImportedEpisodes:
        """The episodes passed through a dataset's `convert(format, episode)` (None: as they are)."""
        if convert is None:
            return self
        return ImportedEpisodes(self.source, self.format, [convert(self.format, e) for e in self.episodes])


def imported_episode(path: str | Path, state: np.ndarray, action: np.ndarray, *, env_id: str, fps: float,
                     source: str, seed: int | None = None, extra: dict[str, Any] | None = None,
                     timestamp: np.ndarray | None = None, what: str = "episode",
                     videos: list[ImportedVideo] = ()) -> dict[str, Any]:  # fmt: skip
    """One imported episode, checked: equal lengths, at least one step, finite numbers.

    `what` names the episode in errors (e.g. "observations_seq.npy, episode 12"); `videos`
    are its cameras' frames (already checked against the episode by the reader)."""
    if not is_positive_number(fps):
        raise RecordingError(path, f"{what}: fps must be a positive number, got {fps!r}")
    if not isinstance(env_id, str) or not env_id:
        raise RecordingError(path, f"{what}: env_id must be a non-empty string, got {env_id!r}")
    if seed is not None and not (
        isinstance(seed, int) and not isinstance(seed, bool) and SEED_RANGE[0] <= seed <= SEED_RANGE[1]
    ):
        raise RecordingError(path, f"{what}: seed must be an integer in [{SEED_RANGE[0]}, {SEED_RANGE[1]}] or null, "
                                   f"got {seed!r}")  # fmt: skip
    for name, values in (("state", state), ("action", action)):
        if np.iscomplexobj(values):
            raise RecordingError(
                path, f"{what}: {name} is complex ({np.asarray(values).dtype}); a state or action is real"
            )
    state = np.asarray(state, dtype=np.float32)
    action = np.asarray(action, dtype=np.float32)
    if state.ndim != 2 or action.ndim != 2:
        raise RecordingError(
            path, f"{what}: state and action must be 2-D [T, D], got {state.shape} and {action.shape}"
        )
    if len(state) == 0 or len(state) != len(action):
        raise RecordingError(
            path, f"{what}: {len(state)} states and {len(action)} actions (need as many, at least 1)"
        )
    for name, values in (("state", state), ("action", action)):
        bad = ~np.isfinite(values)
        if bad.any():
            step, dim = np.argwhere(bad)[0]
            raise RecordingError(path, f"{what}: {name} has {int(bad.sum())} non-finite values (first at step {step}, "
                                       f"dim {dim}: {values[step, dim]})")  # fmt: skip
    if timestamp is None:
        timestamp = np.arange(len(state), dtype=np.float64) / float(fps)
    cameras = [{"name": v.camera, "width": v.width, "height": v.height, "file": Path(v.file).name, "codec": v.codec,
                "lossless": v.lossless} for v in videos]  # fmt: skip
    metadata = {"schema_version": "1.0", "env_id": env_id, "fps": float(fps), "seed": seed, "num_steps": len(state),
                "cameras": cameras, "source": source, "extra": dict(extra or {})}  # fmt: skip
    episode = {"path": str(path), "metadata": metadata, "camera_files": {v.camera: v.file for v in videos},
               "timestamp": np.asarray(timestamp, np.float64), "state": state, "action": action}  # fmt: skip
    if videos:
        episode["camera_refs"] = {v.camera: v.file for v in videos}
        episode["camera_offsets"] = {v.camera: v.first_frame for v in videos}
    return episode


@dataclass(frozen=True)
class ForeignSource:
    """A dataset in another format, not read yet: what the catalog hands a stage. Ingest calls
    `read()` (every episode read and validated); the stages after it need only `root`, which
    the steps table's video references are relative to."""

    root: Path
    format: str
    read: Callable[[], ImportedEpisodes]


@dataclass
class TablesExport:
    """A dataset's tables on their way to another format, with the names of their columns and
    the folder the steps table's video references are relative to (None: no cameras)."""

    steps: pa.Table
    episodes: pa.Table
    state_names: list[str] | None = None
    action_names: list[str] | None = None
    raw_root: Path | None = None


def exported_metadata(episodes: pa.Table, exported_cameras: tuple[str, ...] = ()) -> list[dict[str, Any]]:
    """Each episode's metadata as an export carries it: the split as ingested pinned in
    `extra.split`, its name, and the cameras dropped (a format that carries frames describes
    them itself; those it does not carry are listed in `extra.cameras_not_exported`)."""
    metas = [json.loads(m) for m in episodes.column("metadata_json").to_pylist()]
    for meta, split, name in zip(
        metas, episodes.column("split").to_pylist(), episodes.column("episode_name").to_pylist()
    ):
        meta.setdefault("extra", {})["split"] = split
        meta["episode_name"] = name
        left_out = [c["name"] for c in meta.get("cameras") or [] if c["name"] not in exported_cameras]
        if left_out:
            meta["extra"]["cameras_not_exported"] = left_out
        meta["cameras"] = []
    return metas


def inside_source(root: str | Path, relative: str | Path, what: str = "file") -> Path:
    """`root / relative`, refused unless it stays in the source folder: a path a foreign index
    names (absolute, or climbing out with ..) or a symlink that leads out of the folder would
    have the import read, and the steps table point at, files that are not the dataset's. As
    for our own recordings, the folder's DVC cache is allowed (DVC's link cache types)."""
    root = Path(root)
    if Path(relative).is_absolute() or ".." in Path(relative).parts:
        raise DatasetFileError(root / Path(relative).name, f"{what} {str(relative)!r} is not a path inside the "
                                                          f"dataset {root}")  # fmt: skip
    path = root / relative
    resolved = Path(os.path.realpath(path))  # realpath, unlike Path.resolve, does not raise on a loop
    roots = link_roots(root)
    if not any(resolved.is_relative_to(r) for r in roots):
        raise DatasetFileError(path, f"{what} resolves to {resolved}, outside the dataset {roots[0]} (allowed: the "
                                     "dataset and its DVC cache)")  # fmt: skip
    return path


def files_inside_source(root: str | Path, folder: str | Path, what: str = "file") -> None:
    """Every file and folder under `root / folder` (a library reads them, not us) stays in the
    source folder; see `inside_source`."""
    root = Path(root)
    for dirpath, dirnames, filenames in os.walk(root / folder):  # os.walk does not follow folder links
        for name in (*dirnames, *filenames):
            inside_source(root, (Path(dirpath) / name).relative_to(root), what)
