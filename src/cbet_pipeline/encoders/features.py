"""The visual observation of the paper's real-robot setup, built for any recorded dataset.

    observation = [embedding(camera_1), ..., embedding(camera_C), proprio x R]

Each camera has its own BYOL-fine-tuned ResNet-18 (512 numbers per frame). Proprioception
is (sin, cos) of the robot's joint positions, repeated R times so that it weighs about as
much as the images in the first linear layer (the paper: 7 joints x 2 x 74 = 1036 numbers
beside 2 x 512). Block push has no joints: its proprio part is the effector's (x, y)
position in metres, state dimensions 6 and 7, as the nearest thing to a joint reading.
A reading that is not an angle (the fork road's speed) is taken as it is
(`proprio_encoding: linear`); the policy's normaliser standardises it like any column.

The features table (one row per steps-table row, same order) stores the embeddings and the
proprio part; `observation_matrix` concatenates them in the configured order.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path

import numpy as np
import pyarrow as pa
import torch
import torch.nn as nn

from cbet_pipeline.data.frames import iter_episode_frames
from cbet_pipeline.data.tables import column_to_numpy, fixed_size_list
from cbet_pipeline.data.windows import NORMALIZER_CHUNK_ROWS, ConcatenatedRows
from cbet_pipeline.encoders.byol import (
    EMBEDDING_DIM,
    STAGES,
    BYOLConfig,
    autocast,
    backbone_stages,
    embed_frames,
    load_encoder,
    normalised_images,
    save_encoder,
)
from cbet_pipeline.files import staged_directory
from cbet_pipeline.progress import progress

VISUAL_CONFIG_FILE = "visual_observation.json"
PROPRIO_ENCODINGS = ("angle", "linear")  # (sin, cos) of a joint angle; a reading as it is (a speed)


@dataclass(frozen=True)
class VisualObservationConfig:
    cameras: tuple[str, ...] = ("overhead", "front")
    proprio_indices: tuple[int, ...] = (6, 7)  # block push: effector x, y in the 16-D state
    proprio_repeat: int = 256  # 2 dims x (sin, cos) x 256 = 1024, as much as the two cameras
    embed_batch_size: int = 256
    # The ResNet stage whose spatial map `encode` also stores per frame, for keypoint heads
    # (layer2: 128 x 12 x 12 at 96 px, layer3: 256 x 6 x 6); None stores pooled embeddings only.
    map_stage: str | None = "layer4"
    proprio_encoding: str = "angle"  # one of PROPRIO_ENCODINGS

    def __post_init__(self) -> None:
        if not self.cameras:
            raise ValueError("a visual observation needs at least one camera")
        if len(set(self.cameras)) != len(self.cameras):
            raise ValueError(f"cameras repeat: {self.cameras}")
        if self.proprio_repeat < 0:
            raise ValueError(f"proprio_repeat must be >= 0, got {self.proprio_repeat}")
        if self.map_stage is not None and self.map_stage not in STAGES:
            raise ValueError(f"map_stage must be one of {STAGES} or null, got {self.map_stage!r}")
        if self.proprio_encoding not in PROPRIO_ENCODINGS:
            raise ValueError(
                f"proprio_encoding must be one of {PROPRIO_ENCODINGS}, got {self.proprio_encoding!r}"
            )

    @property
    def proprio_width(self) -> int:
        """Numbers per proprio reading before the repeat: the features table's proprio column."""
        return (2 if self.proprio_encoding == "angle" else 1) * len(self.proprio_indices)

    @property
    def proprio_dim(self) -> int:
        return self.proprio_width * self.proprio_repeat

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
            map_stage=d.get("map_stage"),
            # encoders saved before the field: angles
            proprio_encoding=str(d.get("proprio_encoding", "angle")),
        )


def embedding_column(camera: str) -> str:
    return f"{camera}_embedding"


def proprio_features(
    states: np.ndarray, indices: tuple[int, ...], repeat: int, encoding: str = "angle"
) -> np.ndarray:
    """The chosen state dimensions, as (sin, cos) (`encoding="angle"`) or as they are
    ("linear"), tiled `repeat` times: [N, width * repeat]."""
    states = np.asarray(states, np.float32)
    if states.ndim != 2 or (len(indices) and max(indices) >= states.shape[1]):
        raise ValueError(f"states of shape {states.shape} have no dimensions {list(indices)}")
    if encoding not in PROPRIO_ENCODINGS:
        raise ValueError(f"proprio encoding must be one of {PROPRIO_ENCODINGS}, got {encoding!r}")
    q = states[:, list(indices)]
    readings = np.concatenate([np.sin(q), np.cos(q)], axis=1) if encoding == "angle" else q
    return np.tile(readings, (1, repeat)).astype(np.float32)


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

    def with_proprio_repeat(self, repeat: int | None) -> VisualEncoder:
        """The same encoder with the policy's own weighting of proprio (`train_visual.proprio_repeat`:
        copies of each proprio number beside the embeddings; 0 leaves proprio out); None keeps it."""
        if repeat is None:
            return self
        return replace(self, config=replace(self.config, proprio_repeat=int(repeat)))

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

    @torch.no_grad()
    def embed_with_maps(self, camera: str, frames: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """Pooled embeddings [N, 512] and the map stage's maps [N, C, H, W] (float16; None
        without a map stage), from one pass through the backbone."""
        stage = self.config.map_stage
        if stage is None:
            return self.embed(camera, frames), None
        backbone, precision = self.backbones[camera].eval(), self.byol_configs[camera].precision
        batch = self.config.embed_batch_size
        pooled = np.empty((len(frames), EMBEDDING_DIM), np.float32)
        maps: np.ndarray | None = None
        for i in range(0, len(frames), batch):
            with autocast(precision):
                out = backbone_stages(backbone, normalised_images(frames[i : i + batch]), [stage, "layer4"])
                pooled[i : i + len(out[stage])] = backbone.avgpool(out["layer4"]).flatten(1).float().numpy()
            m = out[stage].float().numpy()
            if maps is None:
                maps = np.empty((len(frames), *m.shape[1:]), MAP_DTYPE)
            maps[i : i + len(m)] = m
        return pooled, maps

    @torch.no_grad()
    def feature_maps(self, images: dict[str, np.ndarray]) -> dict[str, torch.Tensor]:
        """{camera: float32 [N, C, H, W]} maps of the map stage, rounded to the stored float16 so
        that acting sees exactly what training saw."""
        if self.config.map_stage is None:
            raise ValueError(
                "this visual encoder stores no feature maps (visual_observation.map_stage is null)"
            )
        self._check_cameras(images)
        out = {}
        for camera in self.cameras:
            backbone, precision = self.backbones[camera].eval(), self.byol_configs[camera].precision
            with autocast(precision):
                m = backbone_stages(backbone, normalised_images(images[camera]), [self.config.map_stage])
            out[camera] = m[self.config.map_stage].to(torch.float16).float()
        return out

    def _check_cameras(self, images: dict[str, np.ndarray]) -> None:
        missing = [c for c in self.cameras if c not in images]
        if missing:
            raise ValueError(f"images lack cameras {missing}; got {sorted(images)}")

    def proprio(self, states: np.ndarray) -> np.ndarray:
        """The proprio part of an observation: [N, proprio_dim]."""
        c = self.config
        return proprio_features(states, c.proprio_indices, c.proprio_repeat, c.proprio_encoding)

    def encode(self, images: dict[str, np.ndarray], states: np.ndarray) -> np.ndarray:
        """images {camera: uint8 [N, H, W, 3]}, states [N, S] -> observations [N, obs_dim]."""
        self._check_cameras(images)
        parts = [self.embed(c, images[c]) for c in self.cameras]
        parts.append(self.proprio(states))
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


def embed_steps(
    steps: pa.Table, raw_root: str | Path, encoder: VisualEncoder
) -> tuple[pa.Table, FeatureMaps]:
    """The features table (every row of `steps` embedded with each camera's encoder, plus
    proprio) and every row's feature maps per camera (none without a map stage)."""
    n = steps.num_rows
    columns: dict[str, pa.Array] = {
        "episode_index": steps.column("episode_index").combine_chunks(),
        "frame_index": steps.column("frame_index").combine_chunks(),
    }
    maps: dict[str, np.ndarray] = {}
    bar = progress(total=n * len(encoder.cameras), desc="embed frames", unit="img")
    for camera in encoder.cameras:
        pooled, camera_maps = _embed_camera(steps, raw_root, encoder, camera, bar)
        columns[embedding_column(camera)] = fixed_size_list(pooled)
        if camera_maps is not None:
            maps[camera] = camera_maps
    bar.close()
    states = column_to_numpy(steps, "state")
    if encoder.config.proprio_indices:  # a camera-only observation (fork road) stores no proprio column
        c = encoder.config
        columns["proprio"] = fixed_size_list(
            proprio_features(states, c.proprio_indices, 1, c.proprio_encoding)
        )
    index = np.stack(
        [steps.column("episode_index").to_numpy(), steps.column("frame_index").to_numpy()], axis=1
    )
    return pa.table(columns), FeatureMaps(encoder.config.map_stage, maps, index)


def _embed_camera(
    steps: pa.Table, raw_root: str | Path, encoder: VisualEncoder, camera: str, bar
) -> tuple[np.ndarray, np.ndarray | None]:
    """[rows, 512] embeddings (and [rows, C, H, W] maps) of one camera, videos decoded one at a
    time and embedded in full batches."""
    out = np.empty((steps.num_rows, EMBEDDING_DIM), np.float32)
    maps: np.ndarray | None = None
    pending: list[tuple[slice, np.ndarray]] = []
    videos = iter_episode_frames(steps, raw_root, camera)
    while True:
        item = next(videos, None)
        if item is not None:
            pending.append(item)
        if pending and (item is None or sum(len(f) for _, f in pending) >= encoder.config.embed_batch_size):
            emb, emb_maps = encoder.embed_with_maps(camera, np.concatenate([f for _, f in pending]))
            if emb_maps is not None and maps is None:
                maps = np.empty((steps.num_rows, *emb_maps.shape[1:]), MAP_DTYPE)
            at = 0
            for rows, f in pending:
                out[rows] = emb[at : at + len(f)]
                if maps is not None:
                    maps[rows] = emb_maps[at : at + len(f)]
                at += len(f)
            bar.update(at)
            pending = []
        if item is None:
            return out, maps


# ------------------------------------------------------------------- feature maps
MAP_DTYPE = np.float16  # half of float32's disk and memory; post-ReLU activations sit far inside its range
FEATURE_MAPS_FILE = "feature_maps.json"
FEATURE_MAPS_FORMAT, FEATURE_MAPS_VERSION = "cbet-feature-maps", 1


class FeatureMapsError(ValueError):
    """A feature-maps folder that is missing, damaged or does not fit the steps table."""


@dataclass
class FeatureMaps:
    """Every steps-table row's spatial feature map per camera, [rows, C, H, W] float16, with
    the (episode_index, frame_index) of each row so a reader can check it against the steps.

    On disk: one `<camera>.npy` per camera and `index.npy`, then `feature_maps.json` (stage,
    shapes, size and SHA-256 of every file) written last; the folder is replaced atomically.
    Loaded maps are read-only memory maps of those files."""

    stage: str | None
    maps: dict[str, np.ndarray]
    index: np.ndarray  # [rows, 2] int64

    def __post_init__(self) -> None:
        rows = {c: len(m) for c, m in self.maps.items()}
        if any(r != len(self.index) for r in rows.values()):
            raise FeatureMapsError(f"maps have {rows} rows, the index {len(self.index)}")

    @property
    def cameras(self) -> tuple[str, ...]:
        return tuple(self.maps)

    def shape(self, camera: str) -> tuple[int, int, int]:
        return tuple(self.maps[camera].shape[1:])

    def nbytes(self) -> int:
        return sum(m.nbytes for m in self.maps.values())

    def check_rows(self, steps: pa.Table, where: str = "feature maps") -> None:
        """Refuse maps that do not belong row by row to `steps` (re-run the encode pipeline)."""
        if len(self.index) != steps.num_rows:
            raise FeatureMapsError(
                f"{where}: {len(self.index)} rows, the steps table {steps.num_rows}; re-run encode"
            )
        for i, key in enumerate(("episode_index", "frame_index")):
            if not np.array_equal(self.index[:, i], steps.column(key).to_numpy()):
                raise FeatureMapsError(f"{where}: disagree with the steps table on {key!r}; re-run encode")

    def save(self, directory: str | Path) -> Path:
        directory = Path(directory)
        arrays = {f"{c}.npy": np.ascontiguousarray(m, MAP_DTYPE) for c, m in self.maps.items()}
        arrays["index.npy"] = np.ascontiguousarray(self.index, np.int64)
        with staged_directory(directory) as stage:
            files = {name: _write_npy(stage / name, a) for name, a in arrays.items()}
            manifest = {"format": FEATURE_MAPS_FORMAT, "version": FEATURE_MAPS_VERSION, "stage": self.stage,
                        "rows": len(self.index), "cameras": {c: list(self.shape(c)) for c in self.cameras},
                        "dtype": np.dtype(MAP_DTYPE).name, "files": files}  # fmt: skip
            (stage / FEATURE_MAPS_FILE).write_text(json.dumps(manifest, indent=1) + "\n")  # camera order kept
        return directory

    @classmethod
    def load(cls, directory: str | Path) -> FeatureMaps:
        directory = Path(directory)
        path = directory / FEATURE_MAPS_FILE
        try:
            manifest = json.loads(path.read_text())
            if (manifest["format"], manifest["version"]) != (FEATURE_MAPS_FORMAT, FEATURE_MAPS_VERSION):
                raise ValueError(f"format {manifest['format']!r} version {manifest['version']!r}")
            cameras, files, rows = manifest["cameras"], manifest["files"], int(manifest["rows"])
        except (OSError, json.JSONDecodeError, KeyError, TypeError, ValueError) as err:
            raise FeatureMapsError(
                f"{path}: not a feature-maps manifest ({err}); re-run the encode pipeline"
            ) from err
        arrays = {}
        for name, expected in files.items():
            arrays[name] = _read_npy(directory / name, expected)
        maps = {}
        for camera, shape in cameras.items():
            m = arrays.get(f"{camera}.npy")
            if m is None or m.shape != (rows, *shape) or m.dtype != MAP_DTYPE:
                got = None if m is None else f"{m.dtype} {m.shape}"
                raise FeatureMapsError(f"{directory / (camera + '.npy')}: expected {np.dtype(MAP_DTYPE).name} "
                                       f"{(rows, *shape)}, got {got}")  # fmt: skip
            if not all(np.isfinite(m[i : i + 4096]).all() for i in range(0, len(m), 4096)):
                raise FeatureMapsError(f"{directory / (camera + '.npy')}: holds non-finite values")
            maps[camera] = m
        index = arrays.get("index.npy")
        if index is None or index.shape != (rows, 2):
            raise FeatureMapsError(f"{directory / 'index.npy'}: expected [{rows}, 2] row index")
        return cls(manifest["stage"], maps, index)


def _write_npy(path: Path, array: np.ndarray) -> dict:
    """Write `array` to `path` (fsynced) and return its size and SHA-256."""
    with open(path, "wb") as f:
        np.save(f, array, allow_pickle=False)
        f.flush()
        os.fsync(f.fileno())
    return {"bytes": path.stat().st_size, "sha256": _sha256(path)}


def _sha256(path: Path) -> str:
    digest = hashlib.sha256()
    with open(path, "rb") as f:
        while chunk := f.read(1 << 24):
            digest.update(chunk)
    return digest.hexdigest()


def _read_npy(path: Path, expected: dict) -> np.ndarray:
    """`path` as an array, refused unless its size and SHA-256 match the manifest."""
    try:
        size = path.stat().st_size
    except OSError as err:
        raise FeatureMapsError(f"{path}: missing ({err}); re-run the encode pipeline") from err
    if size != expected.get("bytes") or _sha256(path) != expected.get("sha256"):
        raise FeatureMapsError(
            f"{path}: does not match the manifest (changed or half-written); re-run encode"
        )
    try:
        return np.load(path, allow_pickle=False, mmap_mode="r")  # gigabytes of maps stay on disk until read
    except (OSError, ValueError) as err:
        raise FeatureMapsError(f"{path}: not a readable .npy file ({err})") from err


def _check_features(features: pa.Table, steps: pa.Table) -> None:
    if features.num_rows != steps.num_rows:
        raise ValueError(
            f"features table has {features.num_rows} rows, steps table {steps.num_rows}: re-run the encode pipeline"
        )
    for key in ("episode_index", "frame_index"):
        if not np.array_equal(features.column(key).to_numpy(), steps.column(key).to_numpy()):
            raise ValueError(f"features and steps tables disagree on {key!r}: re-run the encode pipeline")


def _finite(obs: np.ndarray, chunk_rows: int = NORMALIZER_CHUNK_ROWS) -> np.ndarray:
    """`obs` once checked to hold only finite numbers, a chunk of rows at a time (a
    memory-mapped column is read through once, never copied whole)."""
    for i in range(0, len(obs), chunk_rows):
        chunk = obs[i : i + chunk_rows]
        if not np.isfinite(chunk).all():
            bad = i + np.flatnonzero(~np.isfinite(chunk).all(axis=1))[:5]
            raise ValueError(f"features table holds non-finite values (rows {bad.tolist()})")
    return obs


def _proprio_columns(features: pa.Table, steps: pa.Table, config: VisualObservationConfig) -> np.ndarray:
    _check_features(features, steps)
    if not config.proprio_indices:
        return np.zeros((features.num_rows, 0), np.float32)
    proprio = column_to_numpy(features, "proprio")
    if proprio.shape[1] != config.proprio_width:
        raise ValueError(f"features proprio has {proprio.shape[1]} columns, config expects {config.proprio_width} "
                         f"({config.proprio_encoding} readings of dimensions {list(config.proprio_indices)})")  # fmt: skip
    return _finite(np.asarray(proprio, np.float32))


def proprio_matrix(features: pa.Table, steps: pa.Table, config: VisualObservationConfig) -> np.ndarray:
    """[rows, proprio_dim] proprio part of the visual observations, checked against the steps table."""
    return np.tile(_proprio_columns(features, steps, config), (1, config.proprio_repeat)).astype(np.float32)


def observation_rows(
    features: pa.Table, steps: pa.Table, config: VisualObservationConfig
) -> ConcatenatedRows:
    """The visual observations (pooled embeddings + proprio), checked row by row against the
    steps table, as rows assembled on demand: the embeddings stay views of the features
    table (of the memory-mapped file it was read from), so training reads only its batches."""
    proprio = _proprio_columns(features, steps, config)
    blocks = []
    for camera in config.cameras:
        column = embedding_column(camera)
        if column not in features.column_names:
            raise KeyError(f"features table has no {column!r} (it has {features.column_names})")
        blocks.append(_finite(column_to_numpy(features, column)))
    if not config.proprio_dim:
        return ConcatenatedRows(tuple(blocks), tuple([1] * len(blocks)))
    return ConcatenatedRows((*blocks, proprio), (*[1] * len(blocks), config.proprio_repeat))


def observation_matrix(features: pa.Table, steps: pa.Table, config: VisualObservationConfig) -> np.ndarray:
    """[rows, obs_dim] visual observations in memory (`observation_rows`, every row)."""
    return observation_rows(features, steps, config).matrix()
