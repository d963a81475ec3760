"""Writing the raw play-recording format: one folder per episode (docs/recording-format.md).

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
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from cbet_pipeline.files import new_stage, publish_directory
from cbet_pipeline.recording.schema import METADATA_FILE, SCHEMA_VERSION, STREAMS_FILE
from cbet_pipeline.recording.video import VideoWriter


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
