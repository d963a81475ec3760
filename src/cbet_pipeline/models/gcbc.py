"""Goal-conditioned behaviour cloning (GCBC, Lynch et al. 2019; the paper's baseline): an MLP
on the current observation concatenated with a goal observation from the same episode's
future, regressing the action with MSE. Unimodal by construction: where play data holds
several ways to reach a goal, it averages them.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field

import torch
import torch.nn as nn
import torch.nn.functional as F


@dataclass
class GCBCConfig:
    """Saved beside the weights. `window` and `goal_length` are 1: one current frame, one goal frame."""

    obs_dim: int
    action_dim: int
    window: int = 1
    goal_length: int = 1
    hidden: int = 256
    n_layer: int = 3  # hidden layers
    dropout: float = 0.1
    action_loss_scale: float = 1e5  # block-push actions are ~1e-2: the same scale as C-BeT's offset loss
    conditioning: str = "goal"
    label_dim: int = 0
    obs_keep: list[int] | None = None
    goal_keep: list[int] | None = None
    extra: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.window != 1 or self.goal_length != 1:
            raise ValueError(
                f"GCBC sees one frame and one goal frame, got window {self.window}, goal {self.goal_length}"
            )
        if self.conditioning != "goal":
            raise ValueError("GCBC is goal-conditioned by definition")

    def to_json(self) -> str:
        return json.dumps(asdict(self), indent=2, sort_keys=True)

    @classmethod
    def from_dict(cls, data: dict) -> GCBCConfig:
        return cls(**data)


class GCBC(nn.Module):
    def __init__(self, config: GCBCConfig):
        super().__init__()
        self.config = config
        layers: list[nn.Module] = []
        width = 2 * config.obs_dim
        for _ in range(config.n_layer):
            layers += [nn.Linear(width, config.hidden), nn.GELU(), nn.Dropout(config.dropout)]
            width = config.hidden
        layers.append(nn.Linear(width, config.action_dim))
        self.mlp = nn.Sequential(*layers)

    def forward(self, obs: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        """obs [B, 1, D] (the last frame is used), goal [B, 1, D] -> action [B, A]."""
        if goal is None:
            raise ValueError("GCBC needs a goal")
        return self.mlp(torch.cat([obs[:, -1], goal[:, 0]], dim=-1))

    def losses(self, batch, bin_centers: torch.Tensor | None = None) -> dict[str, torch.Tensor]:
        predicted = self(batch.obs, batch.goal)
        action_loss = F.mse_loss(predicted, batch.actions[:, -1])
        error = (predicted.detach() - batch.actions[:, -1]).norm(dim=-1).mean()  # as C-BeT's action_error
        return {
            "loss": self.config.action_loss_scale * action_loss,
            "action_loss": action_loss,
            "action_error": error,
        }

    @torch.no_grad()
    def act(
        self, obs, goal, label=None, bin_centers=None, temperature: float = 1.0, generator=None
    ) -> torch.Tensor:
        if goal is None:
            # A goal-removed reference run: GCBC has no unconditional mode, so it sees a zero
            # (mean, after normalisation) goal.
            goal = torch.zeros(obs.shape[0], 1, obs.shape[-1])
        return self(obs, goal)
