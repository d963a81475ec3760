"""Goal-conditioned f-advantage regression (GoFAR, Ma et al. 2022; reference code
JasonMa2016/GoFAR), with the chi-squared divergence.

A discriminator D on (achieved goal, goal) learns, by binary cross-entropy with a gradient
penalty, to tell the pairs of a reached goal (g, g) from the data's (ag_t, g); its logit is the
reward, r = log sigma(D) - log(1 - sigma(D)). The value V(s, g) minimises the dual
(1 - gamma) V(s_0, g) + E[(e + 1)^2], e = r + gamma V_target(s', g) - V(s, g), with s_0 the
episode's first state (the sampler's `first_obs`: the pairing of a goal with where its episode
began is what the dual's first term needs), and the policy regresses the data's actions with
weights relu(e + 1), detached. No hindsight relabelling enters the objective: train it with the
`episode_end` goal rule, each transition with its own episode's outcome.

Its failure to watch (logged): a goal space where r is near-constant sends V off-scale and
relu(e + 1) to 0 for nearly every sample, so the actor stops learning: `weight_nonzero`.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F

from cbet_pipeline.models.goal_reaching import GoalReachingConfig, GoalReachingNet, frozen_copy, mlp


@dataclass
class GoFARConfig(GoalReachingConfig):
    gamma: float | None = 0.98  # the paper's
    gradient_penalty: float = 10.0  # on the discriminator, between reached and data pairs


class GoFAR(GoalReachingNet):
    reads_first_frame = True  # the sampler adds each window's episode's first observation

    def __init__(self, config: GoFARConfig):
        super().__init__(config)
        self.value = mlp(config.obs_dim + self.goal_dim, config.hidden, config.n_layer, 1)
        self.value_target = frozen_copy(self.value)
        self.discriminator = mlp(2 * self.goal_dim, config.hidden, config.n_layer, 1)

    def targets(self):
        return [(self.value_target, self.value)]

    def v(self, net, state: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        return net(torch.cat([state, goal], dim=-1)).squeeze(-1)

    def discriminator_loss(self, achieved: torch.Tensor, goal: torch.Tensor) -> torch.Tensor:
        reached_pairs = torch.cat([goal, goal], dim=-1)
        data_pairs = torch.cat([achieved, goal], dim=-1)
        reached_logit = self.discriminator(reached_pairs)
        data_logit = self.discriminator(data_pairs)
        bce = F.binary_cross_entropy_with_logits(
            reached_logit, torch.ones_like(reached_logit)
        ) + F.binary_cross_entropy_with_logits(data_logit, torch.zeros_like(data_logit))
        # the gradient penalty of GAIL-style discriminators, on points between the two kinds of pair
        mix = torch.rand(len(goal), 1)
        between = (mix * reached_pairs + (1 - mix) * data_pairs).detach().requires_grad_(True)
        (gradient,) = torch.autograd.grad(self.discriminator(between).sum(), between, create_graph=True)
        penalty = (gradient.norm(dim=-1) - 1).pow(2).mean()
        return bce + self.config.gradient_penalty * penalty

    def losses(self, batch, bin_centers=None) -> dict[str, torch.Tensor]:
        if batch.first_obs is None:
            raise ValueError("GoFAR needs each window's episode's first observation (batch.first_obs)")
        gamma = self.config.discount
        state, next_state, action, goal = self.transitions(batch)
        achieved = self.achieved(state)
        with torch.enable_grad():  # validation runs under no_grad; the penalty needs its gradient
            discriminator_loss = self.discriminator_loss(achieved, goal)
        with torch.no_grad():
            reward = self.discriminator(torch.cat([achieved, goal], dim=-1)).squeeze(-1)  # the logit
            next_value = self.v(self.value_target, next_state, goal)
        initial_value = self.v(self.value, batch.first_obs[:, 0], goal)
        residual = reward + gamma * next_value - self.v(self.value, state, goal)
        value_loss = (1 - gamma) * initial_value.mean() + (residual + 1).pow(2).mean()
        weight = torch.relu(residual + 1).detach()
        errors = (self.policy(state, goal) - action).pow(2).sum(dim=-1)
        actor_loss = (weight * errors).mean()
        return {
            "loss": actor_loss + value_loss + discriminator_loss,
            "actor_loss": actor_loss,
            "value_loss": value_loss,
            "discriminator_loss": discriminator_loss,
            "action_loss": errors.mean().detach(),
            "reward_mean": reward.mean(),
            "value_mean": initial_value.mean().detach(),
            "weight_mean": weight.mean(),
            "weight_nonzero": (weight > 0).float().mean(),
        }
