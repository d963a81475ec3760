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
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from cbet_pipeline.recording.video import VideoError, VideoWriter, read_video

SCHEMA_VERSION = "1.0"
SUPPORTED_SCHEMA_VERSIONS = ("1.0",)
METADATA_FILE = "metadata.json"
STREAMS_FILE = "streams.npz"
REQUIRED_METADATA = ("schema_version", "env_id", "fps", "cameras", "seed", "num_steps")
STREAM_NAMES = ("timestamp", "state", "action")


class RecordingError(ValueError):
    """A raw episode that fails validation; the message names the episode and the problem."""

    def __init__(self, episode_dir: str | Path, problem: str):
        self.episode_dir = Path(episode_dir)
        self.problem = problem
        super().__init__(f"episode {self.episode_dir}: {problem}")


@dataclass(frozen=True)
class CameraSpec:
    name: str
    width: int
    height: int
    codec: str = "libx264rgb"
    crf: int = 0

    @property
    def file(self) -> str:
        return f"{self.name}.mp4"

    def to_json(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "width": self.width,
            "height": self.height,
            "file": self.file,
            "codec": self.codec,
            "lossless": self.codec == "libx264rgb" and self.crf == 0,
        }


@dataclass
class RawEpisode:
    """One episode as read back: metadata, the numeric streams and (optionally) the frames."""

    path: Path
    metadata: dict[str, Any]
    timestamp: np.ndarray
    state: np.ndarray
    action: np.ndarray
    frames: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def num_steps(self) -> int:
        return int(self.timestamp.shape[0])

    @property
    def camera_names(self) -> list[str]:
        return [c["name"] for c in self.metadata["cameras"]]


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
        self._tmp_dir = self.episode_dir.with_name(f".tmp-{self.episode_dir.name}")
        if self._tmp_dir.exists():
            shutil.rmtree(self._tmp_dir)
        self._tmp_dir.mkdir(parents=True)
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
        self._tmp_dir.rename(self.episode_dir)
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


# --------------------------------------------------------------------------- reading


def read_metadata(episode_dir: str | Path) -> dict[str, Any]:
    """The episode's metadata, checked for the fields and schema versions we support."""
    episode_dir = Path(episode_dir)
    if not episode_dir.is_dir():
        raise RecordingError(episode_dir, "not a directory")
    if not any(episode_dir.iterdir()):
        raise RecordingError(episode_dir, "empty episode folder")
    path = episode_dir / METADATA_FILE
    if not path.is_file():
        raise RecordingError(episode_dir, f"missing {METADATA_FILE}")
    try:
        metadata = json.loads(path.read_text())
    except (json.JSONDecodeError, UnicodeDecodeError) as err:
        raise RecordingError(episode_dir, f"{METADATA_FILE} is not valid JSON ({err})") from err
    if not isinstance(metadata, dict):
        raise RecordingError(episode_dir, f"{METADATA_FILE} must hold a JSON object")
    missing = [k for k in REQUIRED_METADATA if k not in metadata]
    if missing:
        raise RecordingError(episode_dir, f"{METADATA_FILE} lacks required fields {missing}")
    version = str(metadata["schema_version"])
    if version not in SUPPORTED_SCHEMA_VERSIONS:
        raise RecordingError(
            episode_dir,
            f"unsupported schema_version {version!r} (this reader supports {list(SUPPORTED_SCHEMA_VERSIONS)})",
        )
    if not isinstance(metadata["cameras"], list):
        raise RecordingError(episode_dir, "metadata 'cameras' must be a list")
    for cam in metadata["cameras"]:
        if not isinstance(cam, dict) or not {"name", "width", "height", "file"} <= set(cam):
            raise RecordingError(episode_dir, f"camera entry {cam!r} needs name, width, height, file")
    return metadata


def read_streams(episode_dir: str | Path, metadata: dict[str, Any]) -> dict[str, np.ndarray]:
    """timestamp, state and action arrays, checked for shape, length and finiteness."""
    episode_dir = Path(episode_dir)
    path = episode_dir / STREAMS_FILE
    if not path.is_file():
        raise RecordingError(episode_dir, f"missing {STREAMS_FILE}")
    try:
        with np.load(path, allow_pickle=False) as npz:
            streams = {name: npz[name] for name in npz.files}
    except Exception as err:  # noqa: BLE001 - zipfile/numpy raise many types for a bad file
        raise RecordingError(episode_dir, f"{STREAMS_FILE} cannot be read ({err})") from err
    missing = [s for s in STREAM_NAMES if s not in streams]
    if missing:
        raise RecordingError(episode_dir, f"{STREAMS_FILE} lacks streams {missing}")
    ts, state, action = streams["timestamp"], streams["state"], streams["action"]
    if ts.ndim != 1:
        raise RecordingError(episode_dir, f"timestamp must be 1-D, got shape {ts.shape}")
    for name, arr in (("state", state), ("action", action)):
        if arr.ndim != 2:
            raise RecordingError(episode_dir, f"{name} must be 2-D [steps, dim], got shape {arr.shape}")
    lengths = {"timestamp": len(ts), "state": len(state), "action": len(action)}
    if len(set(lengths.values())) != 1:
        raise RecordingError(episode_dir, f"streams have different lengths {lengths}")
    if len(ts) != int(metadata["num_steps"]):
        raise RecordingError(
            episode_dir, f"metadata says {metadata['num_steps']} steps but streams hold {len(ts)}"
        )
    if len(ts) == 0:
        raise RecordingError(episode_dir, "streams hold no steps")
    for name, arr in (("timestamp", ts), ("state", state), ("action", action)):
        if not np.issubdtype(arr.dtype, np.floating):
            raise RecordingError(episode_dir, f"{name} must be floating point, got {arr.dtype}")
        bad = ~np.isfinite(arr)
        if bad.any():
            first = int(np.argwhere(bad)[0][0])
            kind = "NaN" if np.isnan(arr).any() else "inf"
            raise RecordingError(
                episode_dir, f"{name} holds {int(bad.sum())} non-finite values ({kind}), first at step {first}"
            )
    if np.any(np.diff(ts) <= 0):
        raise RecordingError(episode_dir, "timestamps are not strictly increasing")
    return {
        "timestamp": ts.astype(np.float64),
        "state": state.astype(np.float32),
        "action": action.astype(np.float32),
    }


def read_episode(
    episode_dir: str | Path, load_frames: bool = True, required_cameras: list[str] | None = None
) -> RawEpisode:
    """Read and validate one episode folder; raises RecordingError on any problem.

    With `load_frames=False` the videos are still fully decoded to check that they are
    intact and hold one frame per step, but the pixels are not kept.
    """
    episode_dir = Path(episode_dir)
    metadata = read_metadata(episode_dir)
    streams = read_streams(episode_dir, metadata)
    names = [c["name"] for c in metadata["cameras"]]
    for cam in required_cameras or []:
        if cam not in names:
            raise RecordingError(episode_dir, f"camera {cam!r} is missing (recorded cameras: {names})")
    frames: dict[str, np.ndarray] = {}
    for cam in metadata["cameras"]:
        try:
            video = read_video(episode_dir / cam["file"], expected_frames=len(streams["timestamp"]))
        except VideoError as err:
            raise RecordingError(episode_dir, f"camera {cam['name']!r}: {err}") from err
        if video.shape[1:3] != (int(cam["height"]), int(cam["width"])):
            raise RecordingError(
                episode_dir,
                f"camera {cam['name']!r}: frames are {video.shape[2]}x{video.shape[1]}, "
                f"metadata says {cam['width']}x{cam['height']}",
            )
        if load_frames:
            frames[cam["name"]] = video
    return RawEpisode(episode_dir, metadata, frames=frames, **streams)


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
