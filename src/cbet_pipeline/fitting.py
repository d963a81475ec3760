"""Fit any registered architecture behind the policy interface: samplers from the play
tables, the model from its parameters, the training loop (in this process or data parallel),
and the `Policy` that wraps the result. It sits above `policy.py` because it returns a
`Policy`, and above `evaluation` for the trained keypoints' readout.

`TrainingRecipe` is how a policy is trained; the visual chain and every compared method are
overrides of it (the Kedro stages' own keys are parsed beside their pipeline,
`pipelines/train/config.py`):

    recipe = TrainingRecipe.from_params({"model": {...}, "optimization": {...}})  # unknown keys are refused
    gcbc = recipe.overridden({"architecture": "gcbc", "model": {...}})
    fitted = recipe.fit(steps, episodes, bins.centers, seed=1, distributed=DistributedConfig(nproc_per_node=2))
"""

from __future__ import annotations

import dataclasses
import logging
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import torch
import torch.distributed as dist

from cbet_pipeline.configs import check_field_types, config_from_params
from cbet_pipeline.data.episodes import Episodes
from cbet_pipeline.data.windows import GOAL_RULES
from cbet_pipeline.distributed import DistributedConfig, check_picklable, run_data_parallel
from cbet_pipeline.encoders.features import FeatureMaps, VisualEncoder, observation_rows, proprio_matrix
from cbet_pipeline.encoders.fit import reconstruction_targets
from cbet_pipeline.envs.task import DatasetDescription
from cbet_pipeline.evaluation.readout import trained_keypoint_readout
from cbet_pipeline.models.goal_reaching import DATA_STATISTICS
from cbet_pipeline.models.registry import ARCHITECTURES, BINNED, GOAL_REACHING
from cbet_pipeline.models.training import TrainConfig, TrainResult, train
from cbet_pipeline.models.training_data import TrainingData, build_training_data, keypoint_normalizer
from cbet_pipeline.policy import Policy, VisualPolicy
from cbet_pipeline.seeding import seed_everything

log = logging.getLogger(__name__)


@dataclass
class FittedPolicy:
    policy: Policy | VisualPolicy
    result: TrainResult
    data: TrainingData | None  # None when the fit ran in worker processes (the samplers stayed there)
    # e.g. how well trained keypoints place things
    diagnostics: dict[str, float] = field(default_factory=dict)

    def metrics(self) -> dict[str, float]:
        """What the run measured: speed over all ranks, wall time, the last epoch's losses, the
        diagnostics. Kept out of the policy folder, whose bits repeat run to run."""
        result = self.result
        final = result.history[-1] if result.history else {}
        return {
            "samples_per_s": result.samples_per_s * result.world_size,
            "wall_s": result.wall_s,
            "resumed_from_epoch": float(result.resumed_from_epoch),
            **{k: v for k, v in final.items() if k != "epoch"},
            **self.diagnostics,
        }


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
    if params.get("goal_keep") in GOAL_KEEP_NAMES:
        raise ValueError(f"goal_keep: {params['goal_keep']} names dims the recipe resolves: call "
                         "TrainingRecipe.for_dataset(task) before fitting")  # fmt: skip
    labels: dict[str, np.ndarray | None] = {"train": None, "validation": None}
    if params.get("conditioning") == "label":
        view = Episodes.of(episodes)
        labels = {s: view.labels(int(params["label_dim"]), view.in_split(s)) for s in labels}
    defaults = {f.name: f.default for f in dataclasses.fields(config_cls)}  # one source for the window sizes
    reads_first_frame = bool(getattr(net_cls, "reads_first_frame", False))
    future_field = getattr(net_cls, "future_frame_field", None)  # the config field naming the offset
    future_offset = int(params.get(future_field, defaults[future_field])) if future_field else 0
    data = build_training_data(
        steps, episodes, bin_centers,
        window=params.get("window", defaults["window"]), goal_length=params.get("goal_length", defaults["goal_length"]),
        goal_rule=goal_rule,
        obs_keep=params.get("obs_keep"), goal_keep=params.get("goal_keep"),
        train_labels=labels["train"], validation_labels=labels["validation"], observations=observations,
        maps=maps, first_frame=reads_first_frame, future_offset=future_offset,
        pad_end=bool(getattr(net_cls, "pads_window_end", False)),
    )  # fmt: skip
    extra = {"n_bins": len(bin_centers)} if architecture in BINNED else {}
    action_dim, low_dim = data.train.actions.shape[1], data.train.obs_dim
    normalizer = data.normalizer
    if architecture == "keypoint_cbet":
        if not maps:
            raise ValueError("a keypoint_cbet policy trains on feature maps: pass `maps`")
        cameras = list(maps)
        config = config_cls.for_maps(
            cameras, list(maps[cameras[0]].shape[1:]), low_dim, action_dim, **extra, **params
        )
        normalizer = keypoint_normalizer(config.keypoint_dim, data.normalizer)
    else:
        if maps:
            raise ValueError(f"feature maps are read by the keypoint_cbet architecture, not {architecture!r}")
        config = config_cls(obs_dim=low_dim, action_dim=action_dim, **extra, **params)
    if hasattr(config, "fitted_to"):  # statistics of the training split the network is built on
        view = Episodes.of(episodes)
        config = config.fitted_to(data, float(np.mean(view.length[view.in_split("train")])))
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
# `goal_keep: outcome`: the goal keeps the dataset's outcome dims only; `goal_keep: observation`:
# the dims the observation keeps (`obs_keep`), the paper's whole future frame. Names, so that
# `kedro run --params` can switch them (its values cannot hold a list's commas); resolved by
# `TrainingRecipe.for_dataset`.
OUTCOME_GOAL = "outcome"
OBSERVATION_GOAL = "observation"
GOAL_KEEP_NAMES = (OUTCOME_GOAL, OBSERVATION_GOAL)
# config fields the data sets (sizes, cameras), never a recipe
DATA_FIELDS = ("obs_dim", "action_dim", "n_bins", "cameras", "map_shape", "low_dim", *DATA_STATISTICS)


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
            raise ValueError(
                f"unknown {self.architecture} model parameters {unknown}; known: {sorted(known)}"
            )
        if unknown := sorted(set(self.optimization) - {f.name for f in dataclasses.fields(TrainConfig)}):
            raise ValueError(f"unknown optimization parameters {unknown}; known: "
                             f"{sorted(f.name for f in dataclasses.fields(TrainConfig))}")  # fmt: skip
        if self.goal_rule not in GOAL_RULES:
            raise ValueError(f"goal_rule must be one of {GOAL_RULES}, got {self.goal_rule!r}")
        typed = dict(self.model)
        if typed.get("goal_keep") in GOAL_KEEP_NAMES:  # dims for_dataset resolves
            typed["goal_keep"] = []
        elif isinstance(typed.get("goal_keep"), str):
            raise ValueError(
                f"goal_keep names one of {GOAL_KEEP_NAMES} or lists dims, got {typed['goal_keep']!r}"
            )
        check_field_types(config_cls, typed)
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

    def for_dataset(self, task: DatasetDescription) -> TrainingRecipe:
        """This recipe with `task`'s compact achieved goal where the architecture's reward compares
        achieved goals (WGCSL, GoFAR) and the recipe names none of its own, and `goal_keep:
        outcome` read as those dims (goals by outcome: the kitchen's objects, not its arm), `goal_keep:
        observation` as the observation's (`obs_keep`; all dims where it keeps all)."""
        named = self.model.get("goal_keep")
        if named in GOAL_KEEP_NAMES:
            dims = task.achieved_goal if named == OUTCOME_GOAL else self.model.get("obs_keep")
            goal_keep = None if dims is None else list(dims)
            return dataclasses.replace(self, model={**self.model, "goal_keep": goal_keep}).for_dataset(task)
        if self.architecture not in GOAL_REACHING or "achieved_goal" in self.model:
            return self
        if task.goal_reached_distance is None:
            raise ValueError(f"{self.architecture} rewards reaching a goal, but dataset {task.name!r} defines no "
                             "goal_reached_distance (its description's achieved goal)")  # fmt: skip
        defaults = {
            "achieved_goal": list(task.achieved_goal),
            "goal_threshold": float(task.goal_reached_distance),
        }
        return dataclasses.replace(self, model={**defaults, **self.model})

    def train_config(self, **changes: Any) -> TrainConfig:
        return config_from_params(TrainConfig, {**self.optimization, **changes})

    def fit(self, steps, episodes, bin_centers: np.ndarray, seed: int | None = None,
            distributed: DistributedConfig | None = None, **kwargs: Any) -> FittedPolicy:  # fmt: skip
        """`fit_policy` with this recipe (`seed` replaces the optimisation's); `kwargs` are
        fit_policy's data and hooks (observations, maps, checkpoint_path, on_epoch_end, ...).

        With `distributed.nproc_per_node` N > 1, N workers started by torch's elastic launcher
        each run this fit inside one process group (the loop is data parallel there) and rank
        0's policy comes back; the hooks must then be picklable. Already inside a process group
        (under `torchrun`) it trains as this process's rank."""
        in_group = dist.is_available() and dist.is_initialized()
        if distributed is None or distributed.nproc_per_node == 1 or in_group:
            fitted = self._fit_here(steps, episodes, bin_centers, seed, **kwargs)
        else:
            check_picklable(kwargs)
            fitted = run_data_parallel(
                _fit_rank, distributed, self, (steps, episodes, bin_centers, seed), kwargs
            )[0]
        result = fitted.result
        log.info("%s with %d parameters; %d training windows over %d data-parallel process(es)%s",
                 self.architecture, sum(p.numel() for p in fitted.policy.model.parameters()),
                 result.training_windows, result.world_size,
                 f"; resumed from the checkpoint at epoch {result.resumed_from_epoch}" if result.resumed_from_epoch else "")  # fmt: skip
        return fitted

    def _fit_here(
        self, steps, episodes, bin_centers: np.ndarray, seed: int | None, **kwargs: Any
    ) -> FittedPolicy:
        config = self.train_config(**({} if seed is None else {"seed": int(seed)}))
        return fit_policy(steps, episodes, bin_centers, dict(self.model), config, goal_rule=self.goal_rule,
                          architecture=self.architecture, temperature=self.temperature, **kwargs)  # fmt: skip


def _fit_rank(recipe: TrainingRecipe, args: tuple, fit_kwargs: dict[str, Any]) -> FittedPolicy | None:
    """One rank's share of a data-parallel fit; rank 0 hands the policy back (the others nothing)."""
    fitted = recipe._fit_here(*args, **fit_kwargs)
    return FittedPolicy(fitted.policy, fitted.result, None) if dist.get_rank() == 0 else None


@dataclass(frozen=True)
class HeadPretraining:
    """Pretrain a keypoint model's heads as spatial autoencoders of the frames (a `before_training`
    hook; a dataclass, not a closure, so data-parallel workers can receive it)."""

    maps: dict[str, np.ndarray]
    thumbnails: dict[str, np.ndarray]
    steps: int
    seed: int

    def __call__(self, model: torch.nn.Module) -> None:
        losses = model.pretrain_heads(
            self.maps, self.thumbnails, self.steps, torch.Generator().manual_seed(self.seed)
        )
        log.info("keypoint heads pretrained for %d steps: reconstruction loss %s", self.steps,
                 ", ".join(f"{c} {v[-1]:.5f}" for c, v in losses.items()))  # fmt: skip


def fit_visual_policy(
    recipe: TrainingRecipe,
    task: DatasetDescription,
    steps: pa.Table,
    episodes: pa.Table,
    bin_centers: np.ndarray,
    features: pa.Table,
    feature_maps: FeatureMaps,
    encoder: VisualEncoder,
    recordings_root: str | Path,
    distributed: DistributedConfig | None = None,
    head_pretraining_steps: int = 0,
    **kwargs: Any,
) -> FittedPolicy:
    """C-BeT on the encode stage's camera features, as a `VisualPolicy` (goals: encoded future frames).

    `architecture: keypoint_cbet` reads each camera's feature map through keypoint heads trained
    with the policy (their heads optionally pretrained first), and its diagnostics say how
    precisely the trained keypoints place the task's objects; `cbet` reads the pooled embeddings.
    `kwargs` go to `TrainingRecipe.fit` (checkpoint_path, on_epoch_end)."""
    maps, before_training = None, None
    if recipe.architecture == "keypoint_cbet":
        feature_maps.check_rows(steps)
        if missing := [c for c in encoder.cameras if c not in feature_maps.maps]:
            raise ValueError(
                f"the feature maps have no cameras {missing}: set encode.map_stage and re-run encode"
            )
        maps = {c: feature_maps.maps[c] for c in encoder.cameras}
        observations = proprio_matrix(features, steps, encoder.config)
        if head_pretraining_steps > 0:
            seed = int(recipe.train_config().seed)
            targets, thumbnails = reconstruction_targets(steps, episodes, recordings_root, feature_maps,
                                                         encoder.cameras, seed=seed)  # fmt: skip
            before_training = HeadPretraining(targets, thumbnails, int(head_pretraining_steps), seed)
    else:
        observations = observation_rows(features, steps, encoder.config)  # read a batch at a time
    fitted = recipe.fit(steps, episodes, bin_centers, distributed=distributed, observations=observations, maps=maps,
                        before_training=before_training, **kwargs)  # fmt: skip
    visual = VisualPolicy(fitted.policy, encoder)
    diagnostics: dict[str, float] = {}
    if visual.reads_maps:
        errors = trained_keypoint_readout(task, visual, features, feature_maps, steps, episodes)
        diagnostics = {f"keypoints.{name}.probe_block_xy_mae_m": v for name, v in errors.items()}
        log.info("trained keypoints place the blocks to %s mm",
                 ", ".join(f"{n} {1000 * v:.1f}" for n, v in errors.items()))  # fmt: skip
    return FittedPolicy(visual, fitted.result, fitted.data, diagnostics)


def _check_recipe_keys(params: dict[str, Any]) -> None:
    if unknown := sorted(set(params) - set(RECIPE_KEYS)):
        raise ValueError(f"unknown training recipe parameters {unknown}; a recipe has {list(RECIPE_KEYS)}")
