"""The visual observation of the paper's real-robot setup, built for any recorded dataset.

    observation = [embedding(camera_1), ..., embedding(camera_C), proprio x R]

Each camera has its own BYOL-fine-tuned ResNet-18 (512 numbers per frame). Proprioception
is (sin, cos) of the robot's joint positions, repeated R times so that it weighs about as
much as the images in the first linear layer (the paper: 7 joints x 2 x 74 = 1036 numbers
beside 2 x 512). Block push has no joints: its proprio part is the effector's (x, y)
position in metres, state dimensions 6 and 7, as the nearest thing to a joint reading.

The features table (one row per steps-table row, same order) stores the embeddings and the
proprio part; `observation_matrix` concatenates them in the configured order.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import pyarrow as pa
import torch.nn as nn

from cbet_pipeline.data.tables import column_to_numpy, fixed_size_list
from cbet_pipeline.encoders.byol import EMBEDDING_DIM, BYOLConfig, embed_frames, load_encoder, save_encoder
from cbet_pipeline.files import staged_directory
from cbet_pipeline.progress import progress
from cbet_pipeline.recording import read_video

VISUAL_CONFIG_FILE = "visual_observation.json"


@dataclass(frozen=True)
class VisualObservationConfig:
    cameras: tuple[str, ...] = ("overhead", "front")
    proprio_indices: tuple[int, ...] = (6, 7)  # block push: effector x, y in the 16-D state
    proprio_repeat: int = 256  # 2 dims x (sin, cos) x 256 = 1024, as much as the two cameras
    embed_batch_size: int = 256

    def __post_init__(self) -> None:
        if not self.cameras:
            raise ValueError("a visual observation needs at least one camera")
        if len(set(self.cameras)) != len(self.cameras):
            raise ValueError(f"cameras repeat: {self.cameras}")
        if self.proprio_repeat < 0:
            raise ValueError(f"proprio_repeat must be >= 0, got {self.proprio_repeat}")

    @property
    def proprio_dim(self) -> int:
        return 2 * len(self.proprio_indices) * self.proprio_repeat

    @property
    def obs_dim(self) -> int:
        return EMBEDDING_DIM * len(self.cameras) + self.proprio_dim

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> VisualObservationConfig:
        return cls(
            cameras=tuple(d["cameras"]),
            proprio_indices=tuple(d["proprio_indices"]),
            proprio_repeat=int(d["proprio_repeat"]),
            embed_batch_size=int(d.get("embed_batch_size", 256)),
        )


def embedding_column(camera: str) -> str:
    return f"{camera}_embedding"


def proprio_features(states: np.ndarray, indices: tuple[int, ...], repeat: int) -> np.ndarray:
    """(sin, cos) of the chosen state dimensions, tiled `repeat` times: [N, 2 * len(indices) * repeat]."""
    states = np.asarray(states, np.float32)
    if states.ndim != 2 or (len(indices) and max(indices) >= states.shape[1]):
        raise ValueError(f"states of shape {states.shape} have no dimensions {list(indices)}")
    q = states[:, list(indices)]
    return np.tile(np.concatenate([np.sin(q), np.cos(q)], axis=1), (1, repeat)).astype(np.float32)


@dataclass
class VisualEncoder:
    """Camera encoders plus the proprio rule: turns rendered frames and states into observations."""

    backbones: dict[str, nn.Module]
    byol_configs: dict[str, BYOLConfig]
    config: VisualObservationConfig
    metadata: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        missing = [c for c in self.config.cameras if c not in self.backbones]
        if missing:
            raise ValueError(f"no encoder for cameras {missing}")
        for backbone in self.backbones.values():
            backbone.eval()

    @property
    def cameras(self) -> tuple[str, ...]:
        return self.config.cameras

    @property
    def obs_dim(self) -> int:
        return self.config.obs_dim

    def embed(self, camera: str, frames: np.ndarray, show_progress: bool = False) -> np.ndarray:
        return embed_frames(
            self.backbones[camera],
            frames,
            self.config.embed_batch_size,
            self.byol_configs[camera].precision,
            desc=f"embed {camera}",
            show_progress=show_progress,
        )

    def encode(self, images: dict[str, np.ndarray], states: np.ndarray) -> np.ndarray:
        """images {camera: uint8 [N, H, W, 3]}, states [N, S] -> observations [N, obs_dim]."""
        missing = [c for c in self.cameras if c not in images]
        if missing:
            raise ValueError(f"images lack cameras {missing}; got {sorted(images)}")
        parts = [self.embed(c, images[c]) for c in self.cameras]
        parts.append(proprio_features(states, self.config.proprio_indices, self.config.proprio_repeat))
        return np.concatenate(parts, axis=1)

    def save(self, directory: str | Path) -> Path:
        """`visual_observation.json` and one encoder folder per camera, replaced atomically."""
        directory = Path(directory)
        with staged_directory(directory) as tmp:
            for camera in self.cameras:
                save_encoder(
                    self.backbones[camera], self.byol_configs[camera], tmp / camera, {"camera": camera}
                )
            (tmp / VISUAL_CONFIG_FILE).write_text(
                json.dumps({"visual_observation": self.config.to_dict(), "metadata": self.metadata}, indent=1)
            )
        return directory

    @classmethod
    def load(cls, directory: str | Path) -> VisualEncoder:
        directory = Path(directory)
        path = directory / VISUAL_CONFIG_FILE
        try:
            payload = json.loads(path.read_text())
            config = VisualObservationConfig.from_dict(payload["visual_observation"])
        except (OSError, json.JSONDecodeError, KeyError, TypeError) as err:
            raise ValueError(f"{path}: not a readable visual observation config ({err})") from err
        backbones, configs = {}, {}
        for camera in config.cameras:
            backbones[camera], configs[camera], _ = load_encoder(directory / camera)
        return cls(backbones, configs, config, payload.get("metadata", {}))


def iter_episode_frames(steps: pa.Table, raw_root: str | Path, camera: str):
    """(row slice, uint8 frames) per video referenced by `steps`, in row order, one video decoded at a time."""
    column = f"{camera}_video"
    if column not in steps.column_names:
        cams = [c[: -len("_video")] for c in steps.column_names if c.endswith("_video")]
        raise KeyError(
            f"the steps table has no camera {camera!r} (it has {cams}); re-ingest with that camera"
        )
    refs = steps.column(column).to_pylist()
    frame_index = steps.column("frame_index").to_numpy()
    start = 0
    while start < len(refs):
        stop = start
        while stop < len(refs) and refs[stop] == refs[start]:
            stop += 1
        path = Path(raw_root) / refs[start]
        if not path.is_file():
            raise FileNotFoundError(
                f"{path}: video of camera {camera!r} is missing (rows {start}..{stop - 1})"
            )
        video = read_video(path)
        idx = frame_index[start:stop]
        if idx.max() >= len(video):
            raise ValueError(f"{path}: has {len(video)} frames, the steps table needs frame {int(idx.max())}")
        yield slice(start, stop), video[idx]
        start = stop


def embed_steps(steps: pa.Table, raw_root: str | Path, encoder: VisualEncoder) -> pa.Table:
    """The features table: every row of `steps` embedded with each camera's encoder, plus proprio."""
    n = steps.num_rows
    columns: dict[str, pa.Array] = {
        "episode_index": steps.column("episode_index").combine_chunks(),
        "frame_index": steps.column("frame_index").combine_chunks(),
    }
    bar = progress(total=n * len(encoder.cameras), desc="embed frames", unit="img")
    for camera in encoder.cameras:
        columns[embedding_column(camera)] = fixed_size_list(
            _embed_camera(steps, raw_root, encoder, camera, bar)
        )
    bar.close()
    states = column_to_numpy(steps, "state")
    columns["proprio"] = fixed_size_list(proprio_features(states, encoder.config.proprio_indices, 1))
    return pa.table(columns)


def _embed_camera(
    steps: pa.Table, raw_root: str | Path, encoder: VisualEncoder, camera: str, bar
) -> np.ndarray:
    """[rows, 512] embeddings of one camera, videos decoded one at a time and embedded in full batches."""
    out = np.empty((steps.num_rows, EMBEDDING_DIM), np.float32)
    pending: list[tuple[slice, np.ndarray]] = []
    videos = iter_episode_frames(steps, raw_root, camera)
    while True:
        item = next(videos, None)
        if item is not None:
            pending.append(item)
        if pending and (item is None or sum(len(f) for _, f in pending) >= encoder.config.embed_batch_size):
            emb = encoder.embed(camera, np.concatenate([f for _, f in pending]))
            at = 0
            for rows, f in pending:
                out[rows] = emb[at : at + len(f)]
                at += len(f)
            bar.update(at)
            pending = []
        if item is None:
            return out


def observation_matrix(features: pa.Table, steps: pa.Table, config: VisualObservationConfig) -> np.ndarray:
    """[rows, obs_dim] visual observations, checked row by row against the steps table."""
    if features.num_rows != steps.num_rows:
        raise ValueError(
            f"features table has {features.num_rows} rows, steps table {steps.num_rows}: re-run the encode pipeline"
        )
    for key in ("episode_index", "frame_index"):
        if not np.array_equal(features.column(key).to_numpy(), steps.column(key).to_numpy()):
            raise ValueError(f"features and steps tables disagree on {key!r}: re-run the encode pipeline")
    parts = []
    for camera in config.cameras:
        column = embedding_column(camera)
        if column not in features.column_names:
            raise KeyError(f"features table has no {column!r} (it has {features.column_names})")
        parts.append(column_to_numpy(features, column))
    proprio = column_to_numpy(features, "proprio")
    if proprio.shape[1] != 2 * len(config.proprio_indices):
        raise ValueError(
            f"features proprio has {proprio.shape[1]} columns, config expects {2 * len(config.proprio_indices)}"
        )
    parts.append(np.tile(proprio, (1, config.proprio_repeat)))
    obs = np.concatenate(parts, axis=1).astype(np.float32)
    if not np.isfinite(obs).all():
        bad = np.flatnonzero(~np.isfinite(obs).all(axis=1))[:5]
        raise ValueError(f"features table holds non-finite values (rows {bad.tolist()})")
    return obs
