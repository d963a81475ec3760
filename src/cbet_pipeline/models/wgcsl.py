"""Weighted goal-conditioned supervised learning (WGCSL, Yang et al. 2022; reference code
YangRui2015/AWGCSL): goal-conditioned behaviour cloning on hindsight-relabelled goals, each
sample weighted by how far ahead its goal lies (gamma^(t'-t-1)), by its exponentiated
advantage under a learnt critic (clipped at 10), and down to 0.05 when that advantage falls
below a percentile of recent ones that rises from 0 to 80 over training.

The critic Q(s, g, a) learns by TD from the sparse reward r = 1[|ag_t+1 - g| < eps] on the
compact achieved goal (`goal_reaching`), with a Polyak target and targets clipped to
+-1/(1-gamma); it outputs Q (1-gamma), so its loss stays O(1) whatever the horizon.
V(s, g) = Q(s, g, pi(s, g)). Goals come from the sampler's `random_future` rule:
t' = t+1+floor(U (T-t)), as the paper relabels.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F

from cbet_pipeline.models.goal_reaching import GoalReachingConfig, GoalReachingNet, frozen_copy, mlp


@dataclass
class WGCSLConfig(GoalReachingConfig):
    weight_clip: float = 10.0  # exp(A) clipped here
    baw_max_percentile: float = 80.0  # the advantage threshold's last percentile
    baw_rise_steps: int = 5000  # steps over which the percentile rises from 0
    baw_floor: float = 0.05  # the weight of samples under the threshold
    advantage_memory: int = 10000  # recent advantages the percentile is taken over

    def __post_init__(self) -> None:
        super().__post_init__()
        if not 0 <= self.baw_max_percentile <= 100:
            raise ValueError(f"baw_max_percentile must lie in [0, 100], got {self.baw_max_percentile}")
        if self.baw_rise_steps < 1 or self.advantage_memory < 1:
            raise ValueError("baw_rise_steps and advantage_memory must be at least 1")


class WGCSL(GoalReachingNet):
    def __init__(self, config: WGCSLConfig):
        super().__init__(config)
        inputs = config.obs_dim + self.goal_dim + config.action_dim
        self.critic = mlp(inputs, config.hidden, config.n_layer, 1)
        self.critic_target = frozen_copy(self.critic)
        # recent advantages (not saved: a training statistic, not part of the policy)
        self.register_buffer("advantages", torch.zeros(config.advantage_memory), persistent=False)
        self.register_buffer("filled", torch.zeros((), dtype=torch.long), persistent=False)
        self.register_buffer("steps", torch.zeros((), dtype=torch.long), persistent=False)

    def targets(self):
        return [(self.critic_target, self.critic)]

    def q(self, critic, state: torch.Tensor, goal: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        """Q (1 - gamma) [B]."""
        return critic(torch.cat([state, goal, action], dim=-1)).squeeze(-1)

    def threshold(self, advantages: torch.Tensor) -> torch.Tensor:
        """The rising percentile of the recent advantages, these ones included."""
        c = self.config
        memory = c.advantage_memory
        n = len(advantages)
        at = (self.filled + torch.arange(n)) % memory
        self.advantages[at[-memory:]] = advantages[-memory:]
        self.filled += n
        percentile = c.baw_max_percentile * min(1.0, float(self.steps) / c.baw_rise_steps)
        self.steps += 1
        recent = self.advantages[: min(int(self.filled), memory)]
        return torch.quantile(recent, percentile / 100.0)

    def losses(self, batch, bin_centers=None) -> dict[str, torch.Tensor]:
        c, gamma = self.config, self.config.discount
        state, next_state, action, goal = self.transitions(batch)
        reward = self.reached(self.achieved(next_state), goal)
        scale = 1.0 - gamma  # the critic's output unit
        with torch.no_grad():
            next_value = self.q(self.critic_target, next_state, goal, self.policy(next_state, goal))
            target = (scale * reward + gamma * next_value).clamp(-1.0, 1.0)  # +-1/(1-gamma) in Q's units
            value = self.q(self.critic_target, state, goal, self.policy(state, goal))
            advantage = (target - value) / scale  # r + gamma V(s', g) - V(s, g)
        critic_loss = F.mse_loss(self.q(self.critic, state, goal, action), target)

        with torch.no_grad():
            if self.training:
                tau = self.threshold(advantage)
            else:  # validation: the threshold as it stands, without updating it
                recent = self.advantages[: max(1, min(int(self.filled), c.advantage_memory))]
                tau = torch.quantile(recent, c.baw_max_percentile / 100.0)
            ahead = (batch.goal_start - batch.start - 1).clamp_min(0).float()  # t' - t - 1
            weight = (
                gamma**ahead
                * advantage.exp().clamp(0.0, c.weight_clip)
                * torch.where(advantage >= tau, 1.0, c.baw_floor)
            )
        errors = (self.policy(state, goal) - action).pow(2).sum(dim=-1)
        actor_loss = (weight * errors).mean()
        return {
            "loss": actor_loss + critic_loss,
            "actor_loss": actor_loss,
            "critic_loss": critic_loss,
            "action_loss": errors.mean().detach(),
            "reward_rate": reward.mean(),
            "advantage_mean": advantage.mean(),
            "advantage_threshold": tau,
            "weight_mean": weight.mean(),
            "weight_above_threshold": (advantage >= tau).float().mean(),
        }
