"""Fit any registered architecture behind the policy interface: samplers from the play
tables, the model from its parameters, the training loop, and the `Policy` that wraps the
result. It sits above `policy.py` because it returns a `Policy`.

`TrainingRecipe` is how a policy is trained, read once from `parameters_train.yml`; the
visual chain and every compared method are overrides of it:

    recipe = TrainingRecipe.from_params(params["train"])          # unknown keys are refused
    gcbc = recipe.overridden({"architecture": "gcbc", "model": {...}})
    fitted = recipe.fit(steps, episodes, bins.centers, seed=1)
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch

from cbet_pipeline.configs import check_field_types, config_from_params
from cbet_pipeline.data.episodes import Episodes
from cbet_pipeline.data.windows import GOAL_RULES
from cbet_pipeline.encoders.features import VisualEncoder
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
    data: TrainingData | None  # None when the fit ran in worker processes (the samplers stayed there)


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
    label-conditioned model (`conditioning: label`) gets each episode's label (`Episodes.labels`:
    the recorder's label vector, or the play mode one-hot), `label_dim` of them."""
    if architecture not in ARCHITECTURES:
        raise ValueError(f"unknown architecture {architecture!r}; known: {sorted(ARCHITECTURES)}")
    config_cls, net_cls = ARCHITECTURES[architecture]
    params = dict(model_params)
    labels: dict[str, np.ndarray | None] = {"train": None, "validation": None}
    if params.get("conditioning") == "label":
        view = Episodes.of(episodes)
        labels = {s: view.labels(int(params["label_dim"]), view.in_split(s)) for s in labels}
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
    action_dim, low_dim = data.train.actions.shape[1], data.train.obs_dim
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


RECIPE_KEYS = ("architecture", "model", "optimization", "goal_rule", "temperature")
# config fields the data sets (sizes, cameras), never a recipe
DATA_FIELDS = ("obs_dim", "action_dim", "n_bins", "cameras", "map_shape", "low_dim")


@dataclass(frozen=True)
class TrainingRecipe:
    """How a policy is trained: the network (`architecture` and its config fields in `model`),
    the optimisation (`TrainConfig` fields), how goals are drawn from an episode's future
    (`goal_rule`) and the policy's sampling `temperature`."""

    model: dict[str, Any] = field(default_factory=dict)
    optimization: dict[str, Any] = field(default_factory=dict)
    architecture: str = "cbet"
    goal_rule: str = "episode_end"
    temperature: float = 1.0

    def __post_init__(self) -> None:
        if self.architecture not in ARCHITECTURES:
            raise ValueError(f"unknown architecture {self.architecture!r}; known: {sorted(ARCHITECTURES)}")
        config_cls = ARCHITECTURES[self.architecture][0]
        known = {f.name for f in dataclasses.fields(config_cls)} - set(DATA_FIELDS)
        if unknown := sorted(set(self.model) - known):
            raise ValueError(f"unknown {self.architecture} model parameters {unknown}; known: {sorted(known)}")
        if unknown := sorted(set(self.optimization) - {f.name for f in dataclasses.fields(TrainConfig)}):
            raise ValueError(f"unknown optimization parameters {unknown}; known: "
                             f"{sorted(f.name for f in dataclasses.fields(TrainConfig))}")  # fmt: skip
        if self.goal_rule not in GOAL_RULES:
            raise ValueError(f"goal_rule must be one of {GOAL_RULES}, got {self.goal_rule!r}")
        check_field_types(config_cls, self.model)
        self.train_config()  # the optimisation's types and ranges, before any work

    @classmethod
    def from_params(cls, params: dict[str, Any]) -> TrainingRecipe:
        """A recipe from its parameters block; a key it does not know is an error, not ignored."""
        _check_recipe_keys(params)
        return cls(
            model=dict(params.get("model") or {}),
            optimization=dict(params.get("optimization") or {}),
            architecture=str(params.get("architecture", "cbet")),
            goal_rule=str(params.get("goal_rule", "episode_end")),
            temperature=float(params.get("temperature", 1.0)),
        )

    def overridden(self, overrides: dict[str, Any]) -> TrainingRecipe:
        """This recipe with `overrides` (recipe keys) applied: `optimization` merges key by key;
        `model` merges too, unless the architecture changes to one whose config does not extend
        this one's (C-BeT -> keypoint C-BeT merges, C-BeT -> GCBC starts from the override)."""
        _check_recipe_keys(overrides)
        architecture = str(overrides.get("architecture", self.architecture))
        if architecture not in ARCHITECTURES:
            raise ValueError(f"unknown architecture {architecture!r}; known: {sorted(ARCHITECTURES)}")
        extends = issubclass(ARCHITECTURES[architecture][0], ARCHITECTURES[self.architecture][0])
        model = {**(self.model if extends else {}), **(overrides.get("model") or {})}
        return TrainingRecipe(
            model=model,
            optimization={**self.optimization, **(overrides.get("optimization") or {})},
            architecture=architecture,
            goal_rule=str(overrides.get("goal_rule", self.goal_rule)),
            temperature=float(overrides.get("temperature", self.temperature)),
        )

    def train_config(self, **changes: Any) -> TrainConfig:
        return config_from_params(TrainConfig, {**self.optimization, **changes})

    def fit(self, steps, episodes, bin_centers: np.ndarray, seed: int | None = None, **kwargs: Any) -> FittedPolicy:
        """`fit_policy` with this recipe (`seed` replaces the optimisation's); `kwargs` are
        fit_policy's data and hooks (observations, maps, checkpoint_path, on_epoch_end, ...)."""
        config = self.train_config(**({} if seed is None else {"seed": int(seed)}))
        return fit_policy(steps, episodes, bin_centers, dict(self.model), config, goal_rule=self.goal_rule,
                          architecture=self.architecture, temperature=self.temperature, **kwargs)  # fmt: skip


def _check_recipe_keys(params: dict[str, Any]) -> None:
    if unknown := sorted(set(params) - set(RECIPE_KEYS)):
        raise ValueError(f"unknown training recipe parameters {unknown}; a recipe has {list(RECIPE_KEYS)}")


def split_stage_params(params: dict[str, Any], stage_keys: tuple[str, ...]) -> tuple[dict[str, Any], dict[str, Any]]:
    """(the recipe's part, the stage's own keys) of a training stage's parameters."""
    return ({k: v for k, v in params.items() if k not in stage_keys},
            {k: v for k, v in params.items() if k in stage_keys})  # fmt: skip


TRAIN_KEYS = ("registered_model_name", "distributed")  # the train stage's own keys beside its recipe
VISUAL_KEYS = ("registered_model_name", "proprio_repeat", "proprio_latest_only", "head_pretraining_steps", "distributed")


def training_recipe(params: dict[str, Any]) -> TrainingRecipe:
    """The train stage's recipe (parameters_train.yml)."""
    return TrainingRecipe.from_params(split_stage_params(params, TRAIN_KEYS)[0])


def visual_training_recipe(train_params: dict[str, Any], visual_params: dict[str, Any],
                           encoder: VisualEncoder | None = None) -> TrainingRecipe:  # fmt: skip
    """The visual chain's recipe: the train recipe with parameters_train_visual.yml's overrides.
    `proprio_latest_only: true` shows the proprio numbers (those `encoder` appends after the
    camera embeddings) at the window's last step only (`CBeTConfig.latest_only`)."""
    recipe = training_recipe(train_params).overridden(split_stage_params(visual_params, VISUAL_KEYS)[0])
    latest_only = visual_params.get("proprio_latest_only", False)
    if not isinstance(latest_only, bool):
        raise ValueError(f"train_visual.proprio_latest_only: expected true or false, got {latest_only!r}")
    if not latest_only or encoder is None:  # without the encoder (a parameter check) the layout is not known yet
        return recipe
    if encoder.config.proprio_dim == 0:
        raise ValueError("train_visual.proprio_latest_only needs proprio beside the embeddings (encode.proprio_indices)")
    proprio = list(range(encoder.obs_dim - encoder.config.proprio_dim, encoder.obs_dim))
    return recipe.overridden({"model": {"latest_only": proprio}})
