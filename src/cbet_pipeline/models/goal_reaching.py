"""What the goal-reaching baselines of the paper's Table 3 share (WGCSL, GoFAR: `wgcsl.py`,
`gofar.py`; C-IBC's action box: `ibc.py`): the compact achieved goal their rewards compare, the
action box their actors and energies work in, MLPs, and target networks.

Full-state goals make a sparse goal-reaching reward that never fires (no two play states are
within a threshold in every dimension), so these methods read goals through the dataset's
compact *achieved goal* (block push: the blocks' xy; the kitchen: the objects' joints; the
fork: the car's position), `DatasetDescription.achieved_goal_dims`, in the units of its
`goal_reached_distance`.

The data statistics these configs carry (`achieved_std`, `action_low`, ...) are filled from
the training split by `fitted_to`, once, before training, and saved beside the weights, so a
loaded policy needs nothing but its folder.
"""

from __future__ import annotations

import copy
import dataclasses
import json
from dataclasses import asdict, dataclass, field

import torch
import torch.nn as nn

from cbet_pipeline.models.training_data import TrainingData

# Config fields measured on the training data, never set by a recipe (`fitting.DATA_FIELDS`).
DATA_STATISTICS = ("achieved_std", "action_low", "action_high", "horizon")


def mlp(in_dim: int, hidden: int, n_layer: int, out_dim: int) -> nn.Sequential:
    """`n_layer` ReLU layers of `hidden` units and a linear output: the reference codes' 3 x 256 nets."""
    layers: list[nn.Module] = []
    width = in_dim
    for _ in range(n_layer):
        layers += [nn.Linear(width, hidden), nn.ReLU()]
        width = hidden
    layers.append(nn.Linear(width, out_dim))
    return nn.Sequential(*layers)


def soft_update(target: nn.Module, source: nn.Module, rate: float) -> None:
    """Polyak averaging: target <- (1 - rate) target + rate source."""
    with torch.no_grad():
        for t, s in zip(target.parameters(), source.parameters()):
            t.lerp_(s, rate)


def frozen_copy(module: nn.Module) -> nn.Module:
    """A target network: the module's copy, out of the optimiser's reach (no gradients)."""
    target = copy.deepcopy(module)
    for p in target.parameters():
        p.requires_grad_(False)
    return target


@dataclass
class ActionBox:
    """Actions mapped affinely to [-1, 1] per dimension over the data's range widened by
    `margin` of its width on each side: the space C-IBC draws counter-examples in and the
    actor-critics regress in (block-push actions are ~1e-2, kitchen velocities ~1)."""

    low: torch.Tensor
    high: torch.Tensor

    @classmethod
    def of(cls, low: list[float], high: list[float], margin: float = 0.0) -> ActionBox:
        lo, hi = torch.tensor(low, dtype=torch.float32), torch.tensor(high, dtype=torch.float32)
        width = (hi - lo).clamp_min(1e-6)
        return cls(lo - margin * width, hi + margin * width)

    def normalise(self, actions: torch.Tensor) -> torch.Tensor:
        return 2 * (actions - self.low) / (self.high - self.low) - 1

    def unnormalise(self, actions: torch.Tensor) -> torch.Tensor:
        return self.low + (actions + 1) * (self.high - self.low) / 2


def action_range(data: TrainingData) -> tuple[list[float], list[float]]:
    """Per-dimension min and max of the training split's actions."""
    actions = data.train.actions
    return actions.min(dim=0).values.tolist(), actions.max(dim=0).values.tolist()


@dataclass
class GoalReachingConfig:
    """An actor-critic on (state, compact goal); saved beside the weights.

    A training sample is a transition: `window` 2 is (s_t, s_t+1) and the action a_t; the
    policy acts on the last frame of its window. The goal is one frame, read at the
    `achieved_goal` state dimensions."""

    obs_dim: int
    action_dim: int
    window: int = 2
    goal_length: int = 1
    hidden: int = 256
    n_layer: int = 3
    achieved_goal: list[int] | None = None  # state dims of the compact goal (the dataset's description)
    goal_threshold: float = 0.05  # reached when the compact goals lie this close (their units)
    gamma: float | None = None  # None: 1 - 1/(mean training episode length)
    target_rate: float = 0.005  # Polyak rate of the target networks, per step
    conditioning: str = "goal"
    label_dim: int = 0
    obs_keep: list[int] | None = None
    goal_keep: list[int] | None = None
    # measured on the training split (`fitted_to`)
    achieved_std: list[float] | None = None  # the distance's units (normalised goals' differences)
    action_low: list[float] | None = None
    action_high: list[float] | None = None
    horizon: float | None = None  # mean training episode length, steps
    extra: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.window != 2 or self.goal_length != 1:
            raise ValueError(
                f"{type(self).__name__} learns from transitions (window 2) and one goal frame, "
                f"got window {self.window}, goal {self.goal_length}"
            )
        if self.conditioning != "goal":
            raise ValueError(f"{type(self).__name__} is goal-conditioned by definition")
        if not self.achieved_goal:
            raise ValueError(
                f"{type(self).__name__} needs achieved_goal: the state dims its reward compares "
                "(the dataset description's achieved_goal_dims)"
            )
        for name, keep in (("obs_keep", self.obs_keep), ("goal_keep", self.goal_keep)):
            if keep is not None and (hidden := sorted(set(self.achieved_goal) - set(keep))):
                raise ValueError(
                    f"achieved_goal dims {hidden} are zeroed by {name}: the reward could not see them"
                )
        if not self.goal_threshold > 0:
            raise ValueError(f"goal_threshold must be positive, got {self.goal_threshold}")
        if self.gamma is not None and not 0 < self.gamma < 1:
            raise ValueError(f"gamma must lie in (0, 1), got {self.gamma}")

    @property
    def discount(self) -> float:
        """gamma, or one from the trajectory length: a reward `horizon` steps away still counts."""
        if self.gamma is not None:
            return float(self.gamma)
        if self.horizon is None:
            raise ValueError("gamma is derived from the data: fit the config (`fitted_to`) first")
        return 1.0 - 1.0 / max(float(self.horizon), 2.0)

    def fitted_to(self, data: TrainingData, mean_episode_length: float):
        """This config with the training split's statistics filled in."""
        dims = list(self.achieved_goal)
        low, high = action_range(data)
        return dataclasses.replace(
            self,
            achieved_std=data.normalizer.std[dims].tolist(),
            action_low=low,
            action_high=high,
            horizon=float(mean_episode_length),
        )

    def to_json(self) -> str:
        return json.dumps(asdict(self), indent=2, sort_keys=True)

    @classmethod
    def from_dict(cls, data: dict):
        return cls(**data)


class GoalReachingNet(nn.Module):
    """The parts WGCSL and GoFAR share: the actor pi(s, g) on the normalised state and compact
    goal, regressing normalised actions; the achieved goals of frames; acting."""

    def __init__(self, config: GoalReachingConfig):
        super().__init__()
        if config.achieved_std is None or config.action_low is None:
            raise ValueError(
                f"{type(self).__name__} needs its data statistics: build it from `config.fitted_to(data)`"
            )
        self.config = config
        self.goal_dim = len(config.achieved_goal)
        self.register_buffer("achieved_index", torch.tensor(config.achieved_goal), persistent=False)
        self.register_buffer("achieved_std", torch.tensor(config.achieved_std), persistent=False)
        self.box = ActionBox.of(config.action_low, config.action_high)
        self.actor = mlp(config.obs_dim + self.goal_dim, config.hidden, config.n_layer, config.action_dim)

    def achieved(self, frames: torch.Tensor) -> torch.Tensor:
        """[B, D] normalised frames -> [B, g] their compact goals, normalised."""
        return frames.index_select(-1, self.achieved_index)

    def reached(self, achieved: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        """[B] 1.0 where two normalised compact goals lie within the threshold in the goal's own units."""
        distance = ((achieved - goal) * self.achieved_std).norm(dim=-1)
        return (distance < self.config.goal_threshold).float()

    def policy(self, state: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        """Normalised actions [B, A] for normalised states [B, D] and compact goals [B, g]."""
        return self.actor(torch.cat([state, goal], dim=-1))

    def transitions(self, batch) -> tuple[torch.Tensor, ...]:
        """(s, s', a normalised, g compact) of a batch of windows of two frames."""
        return (
            batch.obs[:, 0],
            batch.obs[:, 1],
            self.box.normalise(batch.actions[:, 0]),
            self.achieved(batch.goal[:, -1]),
        )

    def after_step(self) -> None:
        """Called after every optimiser step: the target networks follow."""
        for target, source in self.targets():
            soft_update(target, source, self.config.target_rate)

    def targets(self) -> list[tuple[nn.Module, nn.Module]]:
        return []

    @torch.no_grad()
    def act(
        self, obs, goal, label=None, bin_centers=None, temperature: float = 1.0, generator=None
    ) -> torch.Tensor:
        """The actor's action for the last frame of each window (deterministic)."""
        if goal is None:  # the goal-removed reference: the goal the normalised data averages to
            goal = torch.zeros(obs.shape[0], 1, obs.shape[-1])
        return self.box.unnormalise(self.policy(obs[:, -1], self.achieved(goal[:, -1])))
