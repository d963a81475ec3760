"""Play-LMP (Lynch et al. 2019, "Learning Latent Plans from Play"): a latent plan space learnt
from windows of play, a plan proposer that maps (current state, goal) into it, and a recurrent
policy that follows a plan towards the goal.

Training windows are `window` (kappa) steps; s_i is the window's first frame. The plan
recogniser, a bidirectional GRU over the window, gives q(z | tau) (training only); the proposer,
an MLP on (s_i, s_g), the learnt prior p(z | s_i, s_g); the policy, a GRU over (s_t, s_g, z)
from the window's start, a mixture of Gaussians over the normalised actions (the paper's
discretised logistic mixture, as robomimic's GMM policies replace it). Loss: the actions' NLL +
beta KL(q || p). The paper's s_g is the window's last frame, but our evaluation goals are
episode ends far beyond kappa: a `far_goal_fraction` of windows take their goal from the
episode's future (the sampler's goal) instead, for the proposer and the policy alike.

At rollout z ~ p(z | s_t, s_g) every kappa steps, the GRU restarting from the plan's first
frame (it is rerun over the frames since, which the policy's history holds); q is never used.
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import asdict, dataclass, field

import torch
import torch.nn as nn

from cbet_pipeline.models.goal_reaching import ActionBox, action_range, mlp
from cbet_pipeline.models.mixture import mixture_choice, mixture_nll, mixture_outputs, spread_components
from cbet_pipeline.models.plans import gaussian_sample, goal_frame, goal_view, kl_divergence
from cbet_pipeline.models.training_data import TrainingData


@dataclass
class PlayLMPConfig:
    """Saved beside the weights. `window` is kappa: the plan's length and its replanning period."""

    obs_dim: int
    action_dim: int
    window: int = 10  # kappa: the paper's 32 steps at 30 Hz is about 1 s, 10 steps at 10 Hz
    goal_length: int = 1
    latent_dim: int = 32
    hidden: int = 256
    beta: float = 0.01
    mixtures: int = 5
    min_std: float = 0.01  # of the normalised actions, in [-1, 1]
    far_goal_fraction: float = 0.5  # windows whose goal is a far future frame, not their last
    conditioning: str = "goal"
    label_dim: int = 0
    obs_keep: list[int] | None = None
    goal_keep: list[int] | None = None
    action_low: list[float] | None = None  # measured on the training split (`fitted_to`)
    action_high: list[float] | None = None
    extra: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.conditioning != "goal":
            raise ValueError("Play-LMP is goal-conditioned by definition")
        if self.window < 2 or self.latent_dim < 1 or self.mixtures < 1:
            raise ValueError("Play-LMP needs window >= 2, latent_dim >= 1 and mixtures >= 1")
        if not 0.0 <= self.far_goal_fraction <= 1.0:
            raise ValueError(f"far_goal_fraction must lie in [0, 1], got {self.far_goal_fraction}")

    def fitted_to(self, data: TrainingData, mean_episode_length: float) -> PlayLMPConfig:
        low, high = action_range(data)
        return dataclasses.replace(self, action_low=low, action_high=high)

    def to_json(self) -> str:
        return json.dumps(asdict(self), indent=2, sort_keys=True)

    @classmethod
    def from_dict(cls, data: dict) -> PlayLMPConfig:
        return cls(**data)


class PlayLMP(nn.Module):
    # Windows start at every step and run past their episode's end (their padded steps carry no
    # action loss): goals near and at the end of play are then trained, as rollouts reach them.
    pads_window_end = True

    def __init__(self, config: PlayLMPConfig):
        super().__init__()
        if config.action_low is None or config.action_high is None:
            raise ValueError("Play-LMP regresses normalised actions: build it from `config.fitted_to(data)`")
        self.config = config
        d, z, h = config.obs_dim, config.latent_dim, config.hidden
        self.box = ActionBox.of(config.action_low, config.action_high)
        self.register_buffer("goal_mask", goal_view(d, config.obs_keep, config.goal_keep), persistent=False)
        self.recogniser = nn.GRU(d, h, batch_first=True, bidirectional=True)
        self.recognised = nn.Linear(2 * h, 2 * z)
        self.proposer = mlp(2 * d, h, 2, 2 * z)
        self.policy = nn.GRU(2 * d + z, h, batch_first=True)
        self.head = nn.Linear(h, mixture_outputs(config.mixtures, config.action_dim))
        spread_components(self.head, config.mixtures, config.action_dim)

    @property
    def replan_every(self) -> int:
        return self.config.window

    def propose(self, state: torch.Tensor, goal: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """p(z | s, g): mean, log variance [B, Z]."""
        mean, log_var = self.proposer(torch.cat([state, goal], dim=-1)).chunk(2, dim=-1)
        return mean, log_var.clamp(-10.0, 10.0)

    def recognise(self, window: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """q(z | tau) of windows [B, T, D]: mean, log variance [B, Z]."""
        _, last = self.recogniser(window)  # [2, B, H]: the forward and the backward pass's final states
        mean, log_var = self.recognised(torch.cat([last[0], last[1]], dim=-1)).chunk(2, dim=-1)
        return mean, log_var.clamp(-10.0, 10.0)

    def action_outputs(self, frames: torch.Tensor, goal: torch.Tensor, plan: torch.Tensor) -> torch.Tensor:
        """The mixture's raw outputs [B, T, ...] for frames [B, T, D] from the plan's start."""
        T = frames.shape[1]
        inputs = torch.cat([frames, goal[:, None].expand(-1, T, -1), plan[:, None].expand(-1, T, -1)], dim=-1)
        out, _ = self.policy(inputs)
        return self.head(out)

    def losses(self, batch, bin_centers=None) -> dict[str, torch.Tensor]:
        c = self.config
        obs = batch.obs
        mean_q, log_var_q = self.recognise(obs)
        z = gaussian_sample(mean_q, log_var_q)
        far = (torch.rand(len(obs)) < c.far_goal_fraction)[:, None]
        goal = torch.where(far, batch.goal[:, -1], obs[:, -1] * self.goal_mask)
        mean_p, log_var_p = self.propose(obs[:, 0], goal)
        kl = kl_divergence(mean_q, log_var_q, mean_p, log_var_p).mean()
        raw = self.action_outputs(obs, goal, z)
        valid = torch.ones(obs.shape[:2], dtype=torch.bool) if batch.inside is None else batch.inside
        nll = mixture_nll(raw[valid], self.box.normalise(batch.actions)[valid], c.mixtures, c.min_std)
        with torch.no_grad():
            chosen = self.box.unnormalise(mixture_choice(raw[:, -1], c.mixtures, c.action_dim, c.min_std))
        return {
            "loss": nll + c.beta * kl,
            "action_nll": nll.detach(),
            "kl": kl.detach(),
            "action_error": (chosen - batch.actions[:, -1]).norm(dim=-1).mean(),
        }

    @torch.no_grad()
    def plan(self, history: torch.Tensor, goal: torch.Tensor | None, generator=None) -> torch.Tensor:
        """z ~ p(z | s_t, s_g) [N, Z]."""
        return gaussian_sample(*self.propose(history[:, -1], goal_frame(history, goal)), generator)

    @torch.no_grad()
    def act_planned(self, history, goal, plan: torch.Tensor, since: int) -> torch.Tensor:
        """The action at the last frame, the GRU run from the plan's first frame (`since` steps back)."""
        c = self.config
        raw = self.action_outputs(history[:, -(since + 1) :], goal_frame(history, goal), plan)
        return self.box.unnormalise(mixture_choice(raw[:, -1], c.mixtures, c.action_dim, c.min_std))

    @torch.no_grad()
    def act(self, obs, goal, label=None, bin_centers=None, temperature: float = 1.0, generator=None):
        """One call without a held plan: plan from the last frame and act on it."""
        return self.act_planned(obs[:, -1:], goal, self.plan(obs, goal, generator), 0)
