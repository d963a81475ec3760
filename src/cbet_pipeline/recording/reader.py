"""Reading the raw play-recording format back, every file checked: a folder's metadata
against the schema, its streams against their shapes and dtypes, its files against where
they may live (inside the dataset, or DVC's cache); and a `RecordingSet` of a whole folder."""

from __future__ import annotations

import json
import math
import os
import stat
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cbet_pipeline.recording.schema import (
    MAX_METADATA_BYTES,
    METADATA_FILE,
    STREAM_NAMES,
    STREAMS_FILE,
    RecordingError,
    validate_metadata,
)
from cbet_pipeline.recording.video import VideoError, check_video, read_video


@dataclass
class RawEpisode:
    """One episode as read back: metadata, the numeric streams and (optionally) the frames."""

    path: Path
    metadata: dict[str, Any]
    timestamp: np.ndarray
    state: np.ndarray
    action: np.ndarray
    frames: dict[str, np.ndarray] = field(default_factory=dict)
    camera_files: dict[str, str] = field(default_factory=dict)  # camera -> the file validated

    @property
    def num_steps(self) -> int:
        return int(self.timestamp.shape[0])


# --------------------------------------------------------------------------- where files may live


def _dvc_cache_dirs(dvc_dir: Path) -> list[Path]:
    """The cache folders of a DVC repository: `.dvc/cache` and any `[cache] dir` in its config."""
    caches = [dvc_dir / "cache"]
    for config in (dvc_dir / "config", dvc_dir / "config.local"):
        try:
            lines = config.read_text(encoding="utf-8").splitlines()
        except (OSError, UnicodeDecodeError):
            continue
        section = ""
        for line in lines:
            line = line.strip()
            if line.startswith("["):
                section = line.strip("[]'\" ").strip()
            elif section == "cache" and "=" in line:
                key, value = (part.strip() for part in line.split("=", 1))
                if key == "dir" and value:
                    caches.append(dvc_dir / Path(value.strip("'\"")).expanduser())  # relative to .dvc/
    return caches


def link_roots(dataset_root: str | Path, allowed_roots: Sequence[str | Path] = ()) -> tuple[Path, ...]:
    """Folders that the dataset's files may resolve into: the dataset itself, the cache of the
    DVC repository around it (DVC's symlink and hardlink cache types leave links into it) and
    `allowed_roots`, for a dataset that really spans folders. All resolved; the dataset first."""
    dataset_root = Path(dataset_root).absolute()
    roots = [Path(os.path.realpath(dataset_root))]
    for start in dict.fromkeys([dataset_root, roots[0]]):  # the repository may hold a symlinked dataset
        for folder in (start, *start.parents):
            if (folder / ".dvc").is_dir():
                roots += _dvc_cache_dirs(folder / ".dvc")
                break
    roots += [Path(r).expanduser().absolute() for r in allowed_roots]
    return tuple(dict.fromkeys(Path(os.path.realpath(r)) for r in roots))


def _check_inside(episode_dir: Path, path: Path, roots: tuple[Path, ...], what: str) -> None:
    """Refuse a file (or folder) that a symlink takes out of the dataset."""
    resolved = Path(os.path.realpath(path))  # realpath, unlike Path.resolve, does not raise on a loop
    if not any(resolved.is_relative_to(root) for root in roots):
        raise RecordingError(
            episode_dir,
            f"{what} {path.name!r} resolves to {resolved}, outside the dataset {roots[0]} "
            "(allowed: the dataset, its DVC cache and IngestConfig.allowed_roots)",
        )


def _require_regular_file(episode_dir: Path, path: Path) -> os.stat_result:
    """stat() a file we are about to open: a folder, a device (/dev/zero) or a pipe is refused
    before anything reads from it, so it can neither hang nor fill memory."""
    try:
        info = path.stat()
    except FileNotFoundError:
        raise RecordingError(episode_dir, f"missing {path.name}") from None
    except OSError as err:  # a symlink loop, a permission problem
        raise RecordingError(episode_dir, f"{path.name} cannot be opened ({err.strerror})") from err
    if stat.S_ISDIR(info.st_mode):
        raise RecordingError(episode_dir, f"{path.name} is a folder, not a file")
    if not stat.S_ISREG(info.st_mode):
        raise RecordingError(episode_dir, f"{path.name} is not a regular file (a device, pipe or socket)")
    return info


# --------------------------------------------------------------------------- reading


def read_metadata(
    episode_dir: str | Path, dataset_root: str | Path | None = None, allowed_roots: Sequence[str | Path] = ()
) -> dict[str, Any]:
    """The episode's metadata, checked against the schema and the schema versions we support."""
    episode_dir = Path(episode_dir)
    return _read_metadata(episode_dir, link_roots(dataset_root or episode_dir.parent, allowed_roots))


def _read_metadata(episode_dir: Path, roots: tuple[Path, ...]) -> dict[str, Any]:
    _check_inside(episode_dir, episode_dir, roots, "episode folder")
    if not episode_dir.is_dir():
        raise RecordingError(episode_dir, "not a directory")
    if not any(episode_dir.iterdir()):
        raise RecordingError(episode_dir, "empty episode folder")
    path = episode_dir / METADATA_FILE
    _check_inside(episode_dir, path, roots, "file")
    size = _require_regular_file(episode_dir, path).st_size
    if size > MAX_METADATA_BYTES:
        raise RecordingError(episode_dir, f"{METADATA_FILE} is {size} bytes, more than {MAX_METADATA_BYTES}")
    try:
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as err:
        raise RecordingError(episode_dir, f"{METADATA_FILE} is not UTF-8 text ({err})") from err
    try:
        metadata = json.loads(text)
    except json.JSONDecodeError as err:
        raise RecordingError(episode_dir, f"{METADATA_FILE} is not valid JSON ({err})") from err
    return validate_metadata(episode_dir, metadata)


MAX_VALUES_PER_STEP = 4096  # per stream and step; with 8-byte values this caps each member's size
STREAM_DTYPES = (np.dtype(np.float16), np.dtype(np.float32), np.dtype(np.float64))
STREAM_NDIM = {"timestamp": 1, "state": 2, "action": 2}
STREAM_STORED_AS = {"timestamp": np.float64, "state": np.float32, "action": np.float32}


def _check_member(
    episode_dir: Path, archive: zipfile.ZipFile, info: zipfile.ZipInfo, num_steps: int, archive_size: int
) -> tuple[int, ...]:
    """Check one .npy member from its zip entry and header alone, before anything is expanded;
    returns its shape."""
    stream = info.filename[: -len(".npy")]
    where = f"{STREAMS_FILE} member {info.filename!r}"
    if info.compress_type != zipfile.ZIP_STORED:
        raise RecordingError(
            episode_dir,
            f"{where} is compressed (zip method {info.compress_type}); streams.npz must be written "
            "uncompressed with np.savez, not np.savez_compressed",
        )
    if info.file_size != info.compress_size or info.file_size > archive_size:
        raise RecordingError(
            episode_dir, f"{where} declares {info.file_size} bytes, inconsistent with the archive"
        )
    with archive.open(info) as member:
        version = np.lib.format.read_magic(member)
        if version == (1, 0):
            shape, _, dtype = np.lib.format.read_array_header_1_0(member)
        elif version == (2, 0):
            shape, _, dtype = np.lib.format.read_array_header_2_0(member)
        else:
            raise RecordingError(episode_dir, f"{where} has unsupported .npy format version {version}")
        header_bytes = member.tell()
    if dtype.hasobject:
        raise RecordingError(
            episode_dir, f"{where} holds Python objects (a pickle); streams must be float arrays"
        )
    if dtype not in STREAM_DTYPES:
        raise RecordingError(episode_dir, f"{stream} must be floating point (float16/32/64), got {dtype}")
    if len(shape) != STREAM_NDIM[stream]:
        dims = "1-D [steps]" if STREAM_NDIM[stream] == 1 else "2-D [steps, dim]"
        raise RecordingError(episode_dir, f"{stream} must be {dims}, got shape {shape}")
    values_per_step = math.prod(shape[1:])
    cap = num_steps * MAX_VALUES_PER_STEP * 8
    data_bytes = math.prod(shape) * dtype.itemsize
    if values_per_step > MAX_VALUES_PER_STEP or data_bytes > cap:
        raise RecordingError(
            episode_dir,
            f"{where} declares shape {shape} ({data_bytes} bytes), more than the cap of "
            f"{MAX_VALUES_PER_STEP} values per step ({cap} bytes for {num_steps} steps)",
        )
    if info.file_size != header_bytes + data_bytes:
        raise RecordingError(
            episode_dir,
            f"{where} holds {info.file_size - header_bytes} data bytes but its header declares "
            f"{data_bytes} (shape {shape} of {dtype})",
        )
    return shape


def read_streams(
    episode_dir: str | Path, metadata: dict[str, Any], roots: tuple[Path, ...] | None = None
) -> dict[str, np.ndarray]:
    """timestamp, state and action arrays, checked for shape, length, size and finiteness.

    Every member of the archive is checked from its zip entry and .npy header before it is
    expanded, so a compressed bomb or a header that claims terabytes costs nothing. Finiteness
    is checked after the cast to the stored dtype: 1e300 is finite in float64, inf in float32.
    """
    episode_dir = Path(episode_dir)
    path = episode_dir / STREAMS_FILE
    _check_inside(episode_dir, path, roots or link_roots(episode_dir.parent), "file")
    archive_size = _require_regular_file(episode_dir, path).st_size
    num_steps = int(metadata["num_steps"])
    raw: dict[str, np.ndarray] = {}
    try:
        with zipfile.ZipFile(path) as archive:
            members = archive.infolist()
            names = [m.filename for m in members]
            expected = [f"{s}.npy" for s in STREAM_NAMES]
            unknown = sorted(set(names) - set(expected))
            if unknown:
                raise RecordingError(
                    episode_dir,
                    f"{STREAMS_FILE} holds unknown members {unknown} (only {expected} are allowed)",
                )
            if len(set(names)) != len(names):
                raise RecordingError(episode_dir, f"{STREAMS_FILE} holds duplicate members {sorted(names)}")
            missing = [s for s in STREAM_NAMES if f"{s}.npy" not in names]
            if missing:
                raise RecordingError(episode_dir, f"{STREAMS_FILE} lacks streams {missing}")
            shapes = {
                m.filename[:-4]: _check_member(episode_dir, archive, m, num_steps, archive_size)
                for m in members
            }
            lengths = {s: shapes[s][0] for s in STREAM_NAMES}
            if len(set(lengths.values())) != 1:
                raise RecordingError(episode_dir, f"streams have different lengths {lengths}")
            if lengths["timestamp"] != num_steps:
                raise RecordingError(
                    episode_dir, f"metadata says {num_steps} steps but streams hold {lengths['timestamp']}"
                )
            for member in members:
                with archive.open(member) as f:
                    raw[member.filename[:-4]] = np.lib.format.read_array(f, allow_pickle=False)
    except RecordingError:
        raise
    except (zipfile.BadZipFile, zipfile.LargeZipFile, OSError, ValueError, EOFError) as err:
        raise RecordingError(episode_dir, f"{STREAMS_FILE} cannot be read ({err})") from err

    streams: dict[str, np.ndarray] = {}
    for name in STREAM_NAMES:
        values = raw[name]
        _check_finite(episode_dir, name, values, "NaN or inf")
        with np.errstate(over="ignore"):
            stored = values.astype(STREAM_STORED_AS[name])
        _check_finite(episode_dir, name, stored, f"values too large for {stored.dtype}")
        streams[name] = stored
    steps_back = np.flatnonzero(np.diff(streams["timestamp"]) <= 0)
    if steps_back.size:
        i = int(steps_back[0])
        ts = streams["timestamp"]
        raise RecordingError(
            episode_dir,
            f"timestamps are not strictly increasing (step {i + 1}: {float(ts[i + 1])!r} after {float(ts[i])!r})",
        )
    return streams


def _check_finite(episode_dir: Path, name: str, values: np.ndarray, kind: str) -> None:
    bad = ~np.isfinite(values)
    if bad.any():
        first = int(np.argwhere(bad)[0][0])
        if kind == "NaN or inf":
            kind = "NaN" if np.isnan(values).any() else "inf"
        raise RecordingError(
            episode_dir, f"{name} holds {int(bad.sum())} non-finite values ({kind}), first at step {first}"
        )


def read_episode(
    episode_dir: str | Path,
    load_frames: bool = True,
    required_cameras: list[str] | None = None,
    dataset_root: str | Path | None = None,
    allowed_roots: Sequence[str | Path] = (),
) -> RawEpisode:
    """Read and validate one episode folder; raises RecordingError on any problem.

    Every file must resolve inside `dataset_root` (default: the folder holding the episode),
    its DVC cache or `allowed_roots`. With `load_frames=False` the videos are still fully
    decoded, one frame at a time, to check that they are intact and hold one frame of the
    declared size per step, but no pixels are kept: memory stays constant however long they are.
    """
    episode_dir = Path(episode_dir)
    roots = link_roots(dataset_root or episode_dir.parent, allowed_roots)
    metadata = _read_metadata(episode_dir, roots)
    streams = read_streams(episode_dir, metadata, roots)
    names = [c["name"] for c in metadata["cameras"]]
    for cam in required_cameras or []:
        if cam not in names:
            raise RecordingError(episode_dir, f"camera {cam!r} is missing (recorded cameras: {names})")
    frames: dict[str, np.ndarray] = {}
    camera_files: dict[str, str] = {}
    for cam in metadata["cameras"]:
        path = episode_dir / cam["file"]
        _check_inside(episode_dir, path, roots, f"camera {cam['name']!r} file")
        size = (cam["width"], cam["height"])
        try:
            if load_frames:
                frames[cam["name"]] = read_video(path, expected_frames=metadata["num_steps"], size=size)
            else:
                check_video(path, expected_frames=metadata["num_steps"], size=size)
        except VideoError as err:
            raise RecordingError(episode_dir, f"camera {cam['name']!r}: {err}") from err
        camera_files[cam["name"]] = cam["file"]
    return RawEpisode(episode_dir, metadata, frames=frames, camera_files=camera_files, **streams)


def list_episode_dirs(root: str | Path) -> list[Path]:
    """Episode folders under a dataset root, sorted; hidden (temporary) folders are skipped."""
    root = Path(root)
    if not root.is_dir():
        raise FileNotFoundError(f"{root}: raw dataset folder does not exist")
    return sorted(p for p in root.iterdir() if p.is_dir() and not p.name.startswith("."))


@dataclass(frozen=True)
class RecordingSet:
    """A folder of episode folders: what a collection run or a robot logger produced."""

    root: Path

    def episode_dirs(self) -> list[Path]:
        return list_episode_dirs(self.root)

    def __len__(self) -> int:
        return len(self.episode_dirs())
