"""The raw play-recording format: one folder per episode (docs/recording-format.md).

    episode_000042/
      metadata.json    schema version, environment, fps, cameras, seed, free-form extras
      streams.npz      timestamp [N] float64, state [N, S] float32, action [N, A] float32
      <camera>.mp4     one video per camera, N frames

The writer streams steps as a logger would and publishes the folder only when the episode
is closed cleanly (written under a hidden temporary name, then renamed), so a crash never
leaves a half-written episode that looks complete.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import stat
import time
import zipfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cbet_pipeline.configs import is_finite_number, is_int, is_number
from cbet_pipeline.files import new_stage, publish_directory
from cbet_pipeline.recording.video import VideoError, VideoWriter, check_video, read_video

SCHEMA_VERSION = "1.0"
SUPPORTED_SCHEMA_VERSIONS = ("1.0",)
METADATA_FILE = "metadata.json"
STREAMS_FILE = "streams.npz"
STREAM_NAMES = ("timestamp", "state", "action")


class RecordingError(ValueError):
    """A raw episode that fails validation; the message names the episode and the problem."""

    def __init__(self, episode_dir: str | Path, problem: str):
        self.episode_dir = Path(episode_dir)
        self.problem = problem
        super().__init__(f"episode {self.episode_dir}: {problem}")


class DatasetFileError(RecordingError):
    """A file or folder of a dataset (not one episode) that fails validation: the message
    names the file and the problem."""

    def __init__(self, path: str | Path, problem: str):
        super().__init__(path, problem)
        self.args = (f"{self.episode_dir}: {problem}",)


@dataclass(frozen=True)
class CameraSpec:
    name: str
    width: int
    height: int
    codec: str = "libx264rgb"
    crf: int = 0
    metres_per_pixel: float | None = None  # table-plane width of one pixel at the image centre

    @property
    def file(self) -> str:
        return f"{self.name}.mp4"

    def to_json(self) -> dict[str, Any]:
        out = {
            "name": self.name,
            "width": self.width,
            "height": self.height,
            "file": self.file,
            "codec": self.codec,
            "lossless": self.codec == "libx264rgb" and self.crf == 0,
        }
        if self.metres_per_pixel is not None:
            out["metres_per_pixel"] = float(self.metres_per_pixel)
        return out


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


class EpisodeWriter:
    """Writes one episode folder step by step; use as a context manager."""

    def __init__(
        self,
        episode_dir: str | Path,
        env_id: str,
        fps: float,
        seed: int | None,
        cameras: list[CameraSpec],
        state_names: list[str] | None = None,
        action_names: list[str] | None = None,
        source: str = "unknown",
        extra: dict[str, Any] | None = None,
    ):
        self.episode_dir = Path(episode_dir)
        if self.episode_dir.exists():
            raise FileExistsError(f"{self.episode_dir} already exists; refusing to overwrite it")
        self._tmp_dir = new_stage(self.episode_dir)
        self.metadata: dict[str, Any] = {
            "schema_version": SCHEMA_VERSION,
            "env_id": env_id,
            "source": source,
            "fps": float(fps),
            "seed": seed,
            "cameras": [c.to_json() for c in cameras],
            "state_names": list(state_names) if state_names else None,
            "action_names": list(action_names) if action_names else None,
            "created_unix": time.time(),
            "extra": dict(extra or {}),
        }
        self._cameras = list(cameras)
        self._videos = {
            c.name: VideoWriter(self._tmp_dir / c.file, c.width, c.height, fps, c.codec, c.crf)
            for c in cameras
        }
        self._timestamp: list[float] = []
        self._state: list[np.ndarray] = []
        self._action: list[np.ndarray] = []
        self._closed = False

    def add_step(
        self,
        timestamp: float,
        state: np.ndarray,
        action: np.ndarray,
        frames: dict[str, np.ndarray] | None = None,
    ) -> None:
        frames = frames or {}
        missing = set(self._videos) - set(frames)
        if missing:
            raise ValueError(f"{self.episode_dir.name}: step lacks frames for cameras {sorted(missing)}")
        self._timestamp.append(float(timestamp))
        self._state.append(np.asarray(state, dtype=np.float32).copy())
        self._action.append(np.asarray(action, dtype=np.float32).copy())
        for name, video in self._videos.items():
            video.write(frames[name])

    def close(self, extra: dict[str, Any] | None = None) -> Path:
        """Finish the videos, write streams and metadata, and publish the folder."""
        if self._closed:
            return self.episode_dir
        if not self._timestamp:
            self.abort()
            raise ValueError(f"{self.episode_dir.name}: an episode needs at least one step")
        for video in self._videos.values():
            video.close()
        np.savez(
            self._tmp_dir / STREAMS_FILE,
            timestamp=np.asarray(self._timestamp, dtype=np.float64),
            state=np.stack(self._state),
            action=np.stack(self._action),
        )
        self.metadata["num_steps"] = len(self._timestamp)
        self.metadata["extra"].update(extra or {})
        with open(self._tmp_dir / METADATA_FILE, "w") as f:
            json.dump(_jsonable(self.metadata), f, indent=2)
        publish_directory(self._tmp_dir, self.episode_dir)
        self._closed = True
        return self.episode_dir

    def abort(self) -> None:
        """Drop everything written so far."""
        for video in self._videos.values():
            try:
                video.close()
            except Exception:  # noqa: BLE001 - the folder is removed anyway
                pass
        shutil.rmtree(self._tmp_dir, ignore_errors=True)
        self._closed = True

    def __enter__(self) -> EpisodeWriter:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is not None:
            self.abort()
        else:
            self.close()


def _jsonable(value: Any) -> Any:
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return value


# --------------------------------------------------------------------------- metadata schema

MAX_NUM_STEPS = 10**8  # about 4 months of steps at 10 Hz: anything larger is a corrupt field
MAX_FRAME_SIDE = 16384
MAX_METADATA_BYTES = 16 * 2**20
INT32_RANGE = (-(2**31), 2**31 - 1)
INT64_RANGE = (-(2**63), 2**63 - 1)


def _int_between(low: int, high: int) -> Callable[[Any], bool]:
    return lambda value: is_int(value) and low <= value <= high


def _is_positive_finite(value: Any) -> bool:
    return is_finite_number(value) and value > 0


def _is_str(value: Any) -> bool:
    return isinstance(value, str)


def _is_name(value: Any) -> bool:
    return isinstance(value, str) and value.strip() != ""


def _is_str_list(value: Any) -> bool:
    return isinstance(value, list) and all(isinstance(v, str) for v in value)


def _is_file_in_folder(value: Any) -> bool:
    """A plain file name: no folders, no '..', not absolute, so it cannot point out of the episode."""
    return (
        isinstance(value, str)
        and value not in ("", ".", "..")
        and "/" not in value
        and "\\" not in value
        and "\0" not in value
    )


@dataclass(frozen=True)
class FieldRule:
    """One field of a metadata object: must it be there, may it be null, and what may it hold."""

    name: str
    accepts: Callable[[Any], bool]
    expected: str  # what `accepts` takes, in the words of the error message
    required: bool = False
    nullable: bool = False


METADATA_RULES = (
    FieldRule("schema_version", _is_str, 'a string such as "1.0"', required=True),
    FieldRule("env_id", _is_str, "a string", required=True),
    FieldRule("fps", _is_positive_finite, "a positive finite number", required=True),
    FieldRule("seed", _int_between(*INT64_RANGE), "a 64-bit int or null", required=True, nullable=True),
    FieldRule(
        "num_steps", _int_between(1, MAX_NUM_STEPS), f"an int from 1 to {MAX_NUM_STEPS}", required=True
    ),
    FieldRule("cameras", lambda v: isinstance(v, list), "a list of camera objects", required=True),
    FieldRule("source", _is_str, "a string"),
    FieldRule("state_names", _is_str_list, "a list of strings or null", nullable=True),
    FieldRule("action_names", _is_str_list, "a list of strings or null", nullable=True),
    FieldRule("created_unix", is_number, "a number or null", nullable=True),
    FieldRule("extra", lambda v: isinstance(v, dict), "an object or null", nullable=True),
)
REQUIRED_METADATA = tuple(rule.name for rule in METADATA_RULES if rule.required)
CAMERA_RULES = (
    FieldRule("name", _is_name, "a non-empty string", required=True),
    FieldRule("width", _int_between(1, MAX_FRAME_SIDE), f"an int from 1 to {MAX_FRAME_SIDE}", required=True),
    FieldRule("height", _int_between(1, MAX_FRAME_SIDE), f"an int from 1 to {MAX_FRAME_SIDE}", required=True),
    FieldRule(
        "file",
        _is_file_in_folder,
        "a file name in the episode folder (no folders, no '..', not absolute)",
        required=True,
    ),
    FieldRule("codec", _is_str, "a string"),
    FieldRule("lossless", lambda v: isinstance(v, bool), "true or false"),
    FieldRule(
        "metres_per_pixel", lambda v: is_number(v) and v > 0, "a positive number or null", nullable=True
    ),
)
EXTRA_RULES = (  # the extras that the episodes table reads; anything else in `extra` is free
    FieldRule("mode", _int_between(*INT32_RANGE), "a 32-bit int"),
    FieldRule("mode_name", _is_str, "a string"),
    FieldRule("outcome", lambda v: isinstance(v, dict), "an object"),
)
OUTCOME_RULES = (FieldRule("score", is_number, "a number or null", nullable=True),)

_JSON_TYPE_NAMES = {str: "string", int: "int", float: "float", bool: "bool", list: "array", dict: "object"}


def _describe(value: Any) -> str:
    """A value as an error message shows it: a short repr and its JSON type."""
    text = "null" if value is None else repr(value)
    if len(text) > 40:
        text = text[:37] + "..."
    kind = "null" if value is None else _JSON_TYPE_NAMES.get(type(value), type(value).__name__)
    return f"{text} ({kind})"


def _check_fields(
    episode_dir: Path, record: dict[str, Any], rules: tuple[FieldRule, ...], prefix: str = ""
) -> None:
    """Raise RecordingError naming the first field of `record` that breaks its rule."""
    missing = [prefix + rule.name for rule in rules if rule.required and rule.name not in record]
    if missing:
        raise RecordingError(episode_dir, f"{METADATA_FILE} lacks required fields {missing}")
    for rule in rules:
        if rule.name not in record or (record[rule.name] is None and rule.nullable):
            continue
        if not rule.accepts(record[rule.name]):
            raise RecordingError(
                episode_dir,
                f"{METADATA_FILE} field '{prefix}{rule.name}' must be {rule.expected}, "
                f"got {_describe(record[rule.name])}",
            )


def validate_metadata(episode_dir: str | Path, metadata: Any) -> dict[str, Any]:
    """Check a parsed metadata.json field by field against the schema (docs/recording-format.md).

    Wrong types surface here, with the episode and the field named, instead of as a bare
    TypeError deep in the table builder. Unknown top-level fields are allowed.
    """
    episode_dir = Path(episode_dir)
    if not isinstance(metadata, dict):
        raise RecordingError(
            episode_dir, f"{METADATA_FILE} must hold a JSON object, got {_describe(metadata)}"
        )
    _check_fields(episode_dir, metadata, METADATA_RULES)
    if metadata["schema_version"] not in SUPPORTED_SCHEMA_VERSIONS:
        raise RecordingError(
            episode_dir,
            f"unsupported schema_version {metadata['schema_version']!r} "
            f"(this reader supports {list(SUPPORTED_SCHEMA_VERSIONS)})",
        )
    seen: set[str] = set()
    for i, camera in enumerate(metadata["cameras"]):
        if not isinstance(camera, dict):
            raise RecordingError(
                episode_dir,
                f"{METADATA_FILE} field 'cameras[{i}]' must be a camera object, got {_describe(camera)}",
            )
        _check_fields(episode_dir, camera, CAMERA_RULES, prefix=f"cameras[{i}].")
        if camera["name"] in seen:
            raise RecordingError(
                episode_dir, f"{METADATA_FILE} lists camera {camera['name']!r} twice (duplicate name)"
            )
        seen.add(camera["name"])
    extra = metadata.get("extra") or {}
    _check_fields(episode_dir, extra, EXTRA_RULES, prefix="extra.")
    if "outcome" in extra:
        _check_fields(episode_dir, extra["outcome"], OUTCOME_RULES, prefix="extra.outcome.")
    return metadata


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
