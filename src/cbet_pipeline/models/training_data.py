"""What the training loop learns from: samplers of the train and validation windows, the
normaliser (train statistics only), and a fingerprint of the data that a resumed checkpoint
must match."""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np

from cbet_pipeline.data.windows import (
    Normalizer,
    ObservationProcessor,
    RowSource,
    WindowSampler,
    row_chunks,
    split_arrays,
    take_rows,
)


@dataclass
class TrainingData:
    train: WindowSampler
    validation: WindowSampler | None
    normalizer: Normalizer
    fingerprint: str


def build_training_data(
    steps,
    episodes,
    bin_centers: np.ndarray,
    window: int,
    goal_length: int,
    goal_rule: str = "random_future",
    obs_keep: list[int] | None = None,
    goal_keep: list[int] | None = None,
    train_labels: np.ndarray | None = None,
    validation_labels: np.ndarray | None = None,
    observations: np.ndarray | RowSource | None = None,
    maps: dict[str, np.ndarray] | None = None,
    first_frame: bool = False,
    future_offset: int = 0,
    pad_end: bool = False,
) -> TrainingData:
    """Samplers of the train and validation splits, normalised with train statistics only.

    `observations` [steps rows, D] stand in for the state column (visual features); a
    `RowSource` is read a chunk or a batch at a time, never whole. `maps` {camera: [steps
    rows, C, H, W]} travel beside them (structured observations). `first_frame`: batches carry
    their episodes' first observations; `future_offset`: the frame that many steps after each
    window (`Batch.future_goal`); `pad_end`: windows run past their episode's end (`WindowSampler`)."""
    tr = split_arrays(steps, episodes, "train", observations, maps)
    va = split_arrays(steps, episodes, "validation", observations, maps)
    if len(tr["actions"]) == 0:
        raise ValueError("the episodes table has no training episodes")
    normalizer = Normalizer.fit(tr["states"], rows=tr["rows"])
    processor = ObservationProcessor(normalizer, obs_keep, goal_keep)

    def sampler(arrays, labels):
        return WindowSampler(
            arrays["states"],
            arrays["actions"],
            arrays["first_row"],
            arrays["length"],
            window,
            goal_length,
            processor,
            bin_centers,
            goal_rule,
            labels,
            arrays["maps"],
            arrays["rows"],
            first_frame,
            future_offset,
            pad_end,
        )

    validation = sampler(va, validation_labels) if len(va["actions"]) else None
    return TrainingData(sampler(tr, train_labels), validation, normalizer, _data_fingerprint(tr, bin_centers))


def _data_fingerprint(split: dict, bin_centers: np.ndarray) -> str:
    """SHA-256 of the training split's observations, actions, maps and bin centres, read in
    chunks of rows (the same digest whether the split was copied out or is read in place)."""
    digest = hashlib.sha256()
    chunks = row_chunks(np.arange(len(split["actions"])) if split["rows"] is None else split["rows"])
    for chunk in chunks:
        digest.update(np.ascontiguousarray(take_rows(split["states"], chunk)).tobytes())
    for a in (split["actions"], np.asarray(bin_centers, np.float32)):
        digest.update(np.ascontiguousarray(a).tobytes())
    for camera, m in sorted((split["maps"] or {}).items()):
        digest.update(camera.encode())
        for chunk in chunks:
            digest.update(np.ascontiguousarray(m[chunk]).tobytes())
    return digest.hexdigest()[:16]


def keypoint_normalizer(keypoint_dim: int, low: Normalizer) -> Normalizer:
    """The policy's normaliser of [keypoints, proprio] tokens: keypoint heads normalise their
    own output, so those dimensions pass unchanged (mean 0, std 1); proprio keeps its statistics."""
    return Normalizer(np.concatenate([np.zeros(keypoint_dim, np.float32), low.mean]),
                      np.concatenate([np.ones(keypoint_dim, np.float32), low.std]))  # fmt: skip
