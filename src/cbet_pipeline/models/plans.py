"""What the hierarchical baselines (relay imitation, Play-LMP, GTI) share: a plan held over
several steps, goals read out of the observation window, and diagonal-Gaussian latents.

A planning model has `replan_every`, `plan(history, goal, generator) -> [N, P]` and
`act_planned(history, goal, plan, steps_since_plan) -> [N, A]`; the `Policy` keeps each env
slot's plan between calls and asks for a new one at an episode's first step and every
`replan_every` steps after it (`policy.state.Policy._act`).
"""

from __future__ import annotations

import torch

from cbet_pipeline.data.windows import keep_mask


def goal_view(obs_dim: int, obs_keep: list[int] | None, goal_keep: list[int] | None) -> torch.Tensor:
    """[D] the goal mask, to read goal frames out of observation frames (normalisation is the
    same; only the masks differ). Needs every goal dimension among the observation's."""
    if obs_keep is not None and goal_keep is None:
        raise ValueError("goal frames read from the observation window need goal_keep within obs_keep")
    if obs_keep is not None and (missing := sorted(set(goal_keep) - set(obs_keep))):
        raise ValueError(f"goal dims {missing} are zeroed by obs_keep: a window's frames cannot be its goals")
    return torch.as_tensor(keep_mask(obs_dim, goal_keep))


def goal_frame(history: torch.Tensor, goal: torch.Tensor | None) -> torch.Tensor:
    """[N, D] the goal window's last frame; with the goal removed, zeros: the goal the
    normalised data averages to (the goal-removed reference)."""
    return torch.zeros_like(history[:, -1]) if goal is None else goal[:, -1]


def gaussian_sample(mean: torch.Tensor, log_var: torch.Tensor, generator=None) -> torch.Tensor:
    """A reparameterised draw from the diagonal Gaussian (mean, log variance)."""
    return mean + torch.randn(mean.shape, generator=generator) * (0.5 * log_var).exp()


def kl_divergence(mean_q, log_var_q, mean_p=None, log_var_p=None) -> torch.Tensor:
    """[B] KL(q || p) of diagonal Gaussians, summed over the latent dimensions; p is N(0, I)
    when not given."""
    if mean_p is None:
        return 0.5 * (mean_q.pow(2) + log_var_q.exp() - 1.0 - log_var_q).sum(-1)
    ratio = (log_var_q - log_var_p).exp()
    return 0.5 * (ratio + (mean_q - mean_p).pow(2) / log_var_p.exp() - 1.0 - (log_var_q - log_var_p)).sum(-1)
