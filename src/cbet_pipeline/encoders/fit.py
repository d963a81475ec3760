"""The encode stage as library calls: BYOL per camera on training frames, then the diagnostic."""

from __future__ import annotations

import dataclasses
import logging
import time
from pathlib import Path

import numpy as np
import pyarrow as pa
import torch

from cbet_pipeline.data.episodes import Episodes
from cbet_pipeline.data.frames import load_camera_frames
from cbet_pipeline.data.tables import column_to_numpy
from cbet_pipeline.encoders.byol import BYOL, BYOLConfig, BYOLTrainConfig, resnet18_backbone, train_byol
from cbet_pipeline.encoders.diagnostic import DiagnosticConfig, representation_diagnostic, spatial_diagnostic
from cbet_pipeline.encoders.features import (
    FeatureMaps,
    VisualEncoder,
    VisualObservationConfig,
    embedding_column,
)
from cbet_pipeline.envs.task import DatasetDescription
from cbet_pipeline.seeding import seed_everything

log = logging.getLogger(__name__)


def split_row_mask(steps: pa.Table, episodes: pa.Table, split: str) -> np.ndarray:
    """[rows] bool: the steps-table rows of episodes in `split`."""
    return Episodes.of(episodes).row_mask(split, steps.num_rows)


def training_frames(
    steps: pa.Table, episodes: pa.Table, raw_root: str | Path, camera: str, max_frames: int, seed: int = 0
) -> np.ndarray:
    """Up to `max_frames` frames of `camera` drawn uniformly from the training split's steps."""
    rows = np.flatnonzero(split_row_mask(steps, episodes, "train"))
    if len(rows) == 0:
        raise ValueError("the episodes table has no training episodes to fine-tune encoders on")
    if len(rows) > max_frames:
        rows = np.sort(np.random.default_rng(seed).choice(rows, size=max_frames, replace=False))
    return load_camera_frames(steps.take(rows), raw_root, camera)  # decodes only the frames drawn


def fit_visual_encoder(
    steps: pa.Table,
    episodes: pa.Table,
    raw_root: str | Path,
    observation: VisualObservationConfig,
    byol: BYOLConfig,
    training: BYOLTrainConfig,
    max_frames: int = 20000,
    weights_path: str | None = None,
    on_record=None,
) -> tuple[VisualEncoder, dict[str, list[dict]], dict[str, float]]:
    """One BYOL-fine-tuned ResNet-18 per camera. Returns the encoder, per-camera loss
    histories, and throughput metrics (`<camera>.byol_images_per_s`: augmented views
    through the online and target networks, per second)."""
    backbones, configs, history, metrics = {}, {}, {}, {}
    for camera in observation.cameras:
        frames = training_frames(steps, episodes, raw_root, camera, max_frames, training.seed)
        if frames.shape[1] != frames.shape[2]:
            raise ValueError(f"camera {camera!r}: frames are {frames.shape[1:3]}, square frames expected")
        config = dataclasses.replace(byol, image_size=int(frames.shape[1]))  # views keep the recorded size
        log.info("BYOL for camera %r on %d training frames of %dx%d", camera, len(frames), *frames.shape[1:3])
        seed_everything(training.seed, training.num_threads)  # the projector's initial weights too
        model = BYOL(config, resnet18_backbone(weights_path))
        t0 = time.perf_counter()
        history[camera] = train_byol(
            model, frames, training, desc=f"byol {camera}",
            on_record=(lambda r, c=camera: on_record(c, r)) if on_record else None,
        )  # fmt: skip
        wall = time.perf_counter() - t0
        metrics[f"{camera}.byol_images_per_s"] = training.steps * min(training.batch_size, len(frames)) / wall
        metrics[f"{camera}.byol_final_loss"] = history[camera][-1]["byol_loss"]
        metrics[f"{camera}.byol_wall_s"] = wall
        metrics[f"{camera}.byol_frames"] = float(len(frames))
        backbones[camera], configs[camera] = model.online_backbone, config
    return VisualEncoder(backbones, configs, observation, {"weights_path": weights_path}), history, metrics


def diagnose_features(
    task: DatasetDescription,
    features: pa.Table,
    steps: pa.Table,
    episodes: pa.Table,
    cameras: tuple[str, ...],
    config: DiagnosticConfig,
    feature_maps: FeatureMaps | None = None,
) -> dict[str, dict[str, float]]:
    """The nearest-neighbour diagnostic for each camera's embedding and for all cameras
    together, and, given feature maps, the read-outs of each camera's map."""
    embeddings = {camera: column_to_numpy(features, embedding_column(camera)) for camera in cameras}
    if len(cameras) > 1:
        unit = [e / np.maximum(np.linalg.norm(e, axis=1, keepdims=True), 1e-12) for e in embeddings.values()]
        embeddings["all cameras"] = np.concatenate(unit, axis=1)
    states = column_to_numpy(steps, "state")
    is_validation = split_row_mask(steps, episodes, "validation")
    results = representation_diagnostic(task, embeddings, states, is_validation, config)
    if feature_maps is not None and feature_maps.maps:
        feature_maps.check_rows(steps)
        maps = {camera: feature_maps.maps[camera] for camera in cameras if camera in feature_maps.maps}
        for camera, errors in spatial_diagnostic(task, maps, states, is_validation, config).items():
            results[camera].update(errors)
    return results


def plot_byol_history(history: dict[str, list[dict]]):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 3.8))
    for camera, records in history.items():
        ax.plot([r["step"] for r in records], [r["byol_loss"] for r in records], label=camera)
    ax.set_xlabel("BYOL step")
    ax.set_ylabel("symmetric BYOL loss")
    ax.set_title("BYOL fine-tuning per camera")
    ax.legend()
    fig.tight_layout()
    return fig


def reconstruction_targets(
    steps: pa.Table, episodes: pa.Table, raw_root: str | Path, feature_maps: FeatureMaps, cameras: tuple[str, ...],
    max_frames: int = 20000, downsample: int = 4, seed: int = 0,
) -> tuple[dict[str, torch.Tensor], dict[str, torch.Tensor]]:  # fmt: skip
    """({camera: maps [N, C, H, W]}, {camera: thumbnails [N, 3, H / d, W / d] in [0, 1]}) of up
    to `max_frames` training-split frames: what a keypoint head is pretrained to reconstruct."""
    rows = np.flatnonzero(split_row_mask(steps, episodes, "train"))
    if len(rows) > max_frames:
        rows = np.sort(np.random.default_rng(seed).choice(rows, size=max_frames, replace=False))
    chosen = steps.take(rows)
    maps, thumbnails = {}, {}
    for camera in cameras:
        frames = (
            torch.as_tensor(load_camera_frames(chosen, raw_root, camera)).permute(0, 3, 1, 2).float() / 255
        )
        thumbnails[camera] = torch.nn.functional.avg_pool2d(frames, downsample)
        maps[camera] = torch.as_tensor(feature_maps.maps[camera][rows])
    return maps, thumbnails
