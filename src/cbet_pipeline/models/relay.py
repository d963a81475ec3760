"""Relay imitation learning (RIL; Gupta et al. 2019, "Relay Policy Learning", its imitation part
without the RL fine-tuning): a high-level policy that picks a subgoal state every
`replan_every` (H) steps, held in between, and a low-level goal-conditioned policy that heads
for it.

Relay relabelling on a training window of W_l + 1 frames starting at s_t (at any step of play,
padded past its episode's end with the last frame): the low level learns
a_t from (s_t, s_t+j), j uniform in 1..W_l (within the window); the high level learns
(s_t, g = s_t+j) -> s_t+min(W_l, j) for j up to W_h: with probability W_l / W_h a goal within
the window (its subgoal is itself), otherwise the sampler's goal from the episode's future
(beyond the window, so its subgoal is s_t+W_l, the window's last frame). Subgoals live in the
goal frame's kept dimensions (the dataset's goal mask: block push's block xy, the kitchen's
30 observed joints), and the high level predicts them with a Gaussian mixture, not an MSE, so
that it picks one of the subgoals play reached instead of their average. At rollout the
subgoal is the mean of a mixture component drawn by its weight.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F

from cbet_pipeline.data.windows import keep_mask
from cbet_pipeline.models.goal_reaching import mlp
from cbet_pipeline.models.mixture import mixture_choice, mixture_nll, mixture_outputs, spread_components
from cbet_pipeline.models.plans import goal_frame, goal_view


@dataclass
class RelayConfig:
    """Saved beside the weights. The window is W_l + 1 frames: s_t and the low level's goals."""

    obs_dim: int
    action_dim: int
    window: int = 31  # W_l + 1 (the paper's W_l = 30)
    goal_length: int = 1
    high_horizon: int = 260  # W_h, the paper's
    replan_every: int = 30  # H: the high level's period
    hidden: int = 256
    n_layer: int = 3
    mixtures: int = 5
    min_std: float = 0.01  # of the normalised goal dims
    action_loss_scale: float = 1e5  # block-push actions are ~1e-2: as GCBC's
    conditioning: str = "goal"
    label_dim: int = 0
    obs_keep: list[int] | None = None
    goal_keep: list[int] | None = None
    extra: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.conditioning != "goal":
            raise ValueError("relay imitation is goal-conditioned by definition")
        if self.window < 2 or self.high_horizon < self.window - 1 or self.replan_every < 1:
            raise ValueError(
                "relay imitation needs window >= 2, high_horizon >= window - 1, replan_every >= 1"
            )

    @property
    def low_horizon(self) -> int:
        return self.window - 1

    def to_json(self) -> str:
        return json.dumps(asdict(self), indent=2, sort_keys=True)

    @classmethod
    def from_dict(cls, data: dict) -> RelayConfig:
        return cls(**data)


class Relay(nn.Module):
    # Windows start at every step and run past their episode's end, padded with its last frame:
    # the relabelling's subgoal min(W_l, j) ahead is then the goal itself near the end of play.
    pads_window_end = True

    def __init__(self, config: RelayConfig):
        super().__init__()
        self.config = config
        d = config.obs_dim
        self.register_buffer("goal_mask", goal_view(d, config.obs_keep, config.goal_keep), persistent=False)
        # the kept dims by numpy: torch's nonzero cannot run where the model is built on "meta"
        kept = torch.as_tensor(np.flatnonzero(keep_mask(d, config.goal_keep)))
        self.register_buffer("goal_dims", kept, persistent=False)
        self.subgoal_dim = len(kept)
        self.low = mlp(2 * d, config.hidden, config.n_layer, config.action_dim)
        self.high = mlp(
            2 * d, config.hidden, config.n_layer, mixture_outputs(config.mixtures, self.subgoal_dim)
        )
        spread_components(self.high[-1], config.mixtures, self.subgoal_dim)

    def subgoal_frame(self, kept: torch.Tensor) -> torch.Tensor:
        """[B, g] kept goal dims -> [B, D] a goal frame (the other dims zero, as the mask leaves them)."""
        frame = torch.zeros(*kept.shape[:-1], self.config.obs_dim)
        return frame.index_copy(-1, self.goal_dims, kept)

    def low_action(self, state: torch.Tensor, subgoal: torch.Tensor) -> torch.Tensor:
        return self.low(torch.cat([state, subgoal], dim=-1))

    def losses(self, batch, bin_centers=None) -> dict[str, torch.Tensor]:
        c = self.config
        obs, n = batch.obs, len(batch.obs)
        state, action = obs[:, 0], batch.actions[:, 0]
        rows = torch.arange(n)
        near_j = torch.randint(1, c.low_horizon + 1, (n,))
        near_goal = obs[rows, near_j] * self.goal_mask
        predicted = self.low_action(state, near_goal)
        action_loss = F.mse_loss(predicted, action)
        # the high level: a goal within W_l (its own subgoal) with probability W_l / W_h, else far
        within = (torch.rand(n) < c.low_horizon / c.high_horizon)[:, None]
        goal = torch.where(within, near_goal, batch.goal[:, -1])
        subgoal = torch.where(within, near_goal, obs[:, -1] * self.goal_mask)
        raw = self.high(torch.cat([state, goal], dim=-1))
        nll = mixture_nll(raw, subgoal.index_select(-1, self.goal_dims), c.mixtures, c.min_std)
        return {
            "loss": c.action_loss_scale * action_loss + nll,
            "action_loss": action_loss.detach(),
            "subgoal_nll": nll.detach(),
            "action_error": (predicted.detach() - action).norm(dim=-1).mean(),
        }

    @property
    def replan_every(self) -> int:
        return self.config.replan_every

    @torch.no_grad()
    def plan(self, history: torch.Tensor, goal: torch.Tensor | None, generator=None) -> torch.Tensor:
        """The subgoal frame [N, D] for the last frame and the goal (a mixture component's mean)."""
        raw = self.high(torch.cat([history[:, -1], goal_frame(history, goal)], dim=-1))
        c = self.config
        return self.subgoal_frame(mixture_choice(raw, c.mixtures, self.subgoal_dim, c.min_std, generator))

    @torch.no_grad()
    def act_planned(self, history, goal, plan: torch.Tensor, since: int) -> torch.Tensor:
        return self.low_action(history[:, -1], plan)

    @torch.no_grad()
    def act(self, obs, goal, label=None, bin_centers=None, temperature: float = 1.0, generator=None):
        """One call without a held subgoal: plan from the last frame and act on it."""
        return self.act_planned(obs, goal, self.plan(obs, goal, generator), 0)
