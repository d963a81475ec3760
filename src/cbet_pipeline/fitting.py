"""Fit any registered architecture behind the policy interface: samplers from the play
tables, the model from its parameters, the training loop, and the `Policy` that wraps the
result. It sits above `policy.py` because it returns a `Policy`."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from cbet_pipeline.data.episodes import Episodes
from cbet_pipeline.data.tables import mode_labels
from cbet_pipeline.models.registry import ARCHITECTURES, BINNED
from cbet_pipeline.models.training import (
    TrainConfig,
    TrainingData,
    TrainResult,
    build_training_data,
    keypoint_normalizer,
    train,
)
from cbet_pipeline.policy import Policy
from cbet_pipeline.seeding import seed_everything


@dataclass
class FittedPolicy:
    policy: Policy
    result: TrainResult
    data: TrainingData


def fit_policy(
    steps,
    episodes,
    bin_centers: np.ndarray,
    model_params: dict,
    train_config: TrainConfig,
    goal_rule: str = "episode_end",
    architecture: str = "cbet",
    temperature: float = 1.0,
    checkpoint_path: str | Path | None = None,
    observations: np.ndarray | None = None,
    on_epoch_end: Callable[[int, dict], None] | None = None,
    maps: dict[str, np.ndarray] | None = None,
    before_training: Callable[[torch.nn.Module], None] | None = None,
) -> FittedPolicy:
    """Samplers, model and training loop for any architecture behind the policy interface.

    `model_params` are the architecture's config fields (without obs/action sizes). A
    label-conditioned model (`conditioning: label`) gets one-hot play-metadata modes of
    each episode as its label, `label_dim` of them."""
    if architecture not in ARCHITECTURES:
        raise ValueError(f"unknown architecture {architecture!r}; known: {sorted(ARCHITECTURES)}")
    config_cls, net_cls = ARCHITECTURES[architecture]
    params = dict(model_params)
    labels: dict[str, np.ndarray | None] = {"train": None, "validation": None}
    if params.get("conditioning") == "label":
        view = Episodes.of(episodes)
        labels = {s: mode_labels(view.mode[view.in_split(s)], int(params["label_dim"])) for s in labels}
    defaults = {f.name: f.default for f in dataclasses.fields(config_cls)}  # one source for the window sizes
    data = build_training_data(
        steps, episodes, bin_centers,
        window=params.get("window", defaults["window"]), goal_length=params.get("goal_length", defaults["goal_length"]),
        goal_rule=goal_rule,
        obs_keep=params.get("obs_keep"), goal_keep=params.get("goal_keep"),
        train_labels=labels["train"], validation_labels=labels["validation"], observations=observations,
        maps=maps,
    )  # fmt: skip
    extra = {"n_bins": len(bin_centers)} if architecture in BINNED else {}
    action_dim, low_dim = data.train.actions.shape[1], data.train.obs.shape[1]
    normalizer = data.normalizer
    if architecture == "keypoint_cbet":
        if not maps:
            raise ValueError("a keypoint_cbet policy trains on feature maps: pass `maps`")
        cameras = list(maps)
        config = config_cls.for_maps(cameras, list(maps[cameras[0]].shape[1:]), low_dim, action_dim, **extra, **params)
        normalizer = keypoint_normalizer(config.keypoint_dim, data.normalizer)
    else:
        if maps:
            raise ValueError(f"feature maps are read by the keypoint_cbet architecture, not {architecture!r}")
        config = config_cls(obs_dim=low_dim, action_dim=action_dim, **extra, **params)
    seed_everything(train_config.seed, train_config.num_threads)  # the initial weights come from the run seed
    model = net_cls(config)
    if before_training is not None:  # e.g. pretraining a keypoint model's heads
        before_training(model)
    result = train(model, data.train, data.validation, bin_centers, train_config, checkpoint_path=checkpoint_path,
                   data_fingerprint=data.fingerprint, on_epoch_end=on_epoch_end)  # fmt: skip
    # Only what the run was, never how fast it went: the folder's bits must repeat.
    policy = Policy(model, normalizer, bin_centers, temperature=temperature, metadata={
        "architecture": architecture, "epochs": train_config.epochs, "seed": train_config.seed,
        "goal_rule": goal_rule, "data_fingerprint": data.fingerprint,
    })  # fmt: skip
    return FittedPolicy(policy, result, data)
