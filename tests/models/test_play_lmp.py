"""Play-LMP's plan proposer is what steers its policy: trained on a fixed batch whose actions
head for the goal, the policy planning from the proposer with the goal given acts far better
than with the goal removed, and the KL term (what shows a collapsed plan space) is logged."""

from __future__ import annotations

import torch

from cbet_pipeline.data.windows import Batch
from cbet_pipeline.models.plans import kl_divergence
from cbet_pipeline.models.play_lmp import PlayLMP, PlayLMPConfig


def fixed_batch(n: int = 128, dim: int = 4, window: int = 3) -> Batch:
    g = torch.Generator().manual_seed(0)
    obs = torch.randn(n, window, dim, generator=g)
    goal = torch.randn(n, 1, dim, generator=g)
    actions = (goal[:, :, :2] - obs[:, :, :2]).clamp(-2, 2)  # head for the goal
    inside = torch.ones(n, window, dtype=torch.bool)
    inside[: n // 2, -1] = False  # a padded last step: its action carries no loss
    zeros = torch.zeros(n, dtype=torch.long)
    return Batch(obs=obs, actions=actions, action_bins=torch.zeros(n, window, dtype=torch.long), goal=goal,
                 labels=None, start=zeros, goal_start=zeros, inside=inside)  # fmt: skip


def test_kl_of_identical_gaussians_is_zero_and_grows_with_the_gap():
    mean, log_var = torch.zeros(2, 3), torch.zeros(2, 3)
    torch.testing.assert_close(kl_divergence(mean, log_var, mean, log_var), torch.zeros(2))
    assert (kl_divergence(mean + 1.0, log_var, mean, log_var) > 1.4).all()  # 0.5 * 3 dims * 1^2
    torch.testing.assert_close(
        kl_divergence(mean + 1.0, log_var), kl_divergence(mean + 1.0, log_var, mean, log_var)
    )


def test_the_proposed_plan_and_goal_steer_the_policy_on_a_fixed_batch():
    torch.manual_seed(0)
    batch = fixed_batch()
    config = PlayLMPConfig(obs_dim=4, action_dim=2, window=3, latent_dim=8, hidden=64, mixtures=2,
                           far_goal_fraction=1.0, action_low=[-2.0, -2.0], action_high=[2.0, 2.0])  # fmt: skip
    model = PlayLMP(config)
    optimiser = torch.optim.Adam(model.parameters(), lr=3e-3)
    first = model.losses(batch)
    assert {"loss", "action_nll", "kl", "action_error"} <= set(first)
    for _ in range(200):
        optimiser.zero_grad()
        model.losses(batch)["loss"].backward()
        optimiser.step()
    last = model.losses(batch)
    assert last["loss"] < first["loss"] - 1.0 and torch.isfinite(last["kl"])
    model.eval()
    target = batch.actions[:, 0]
    generator = torch.Generator().manual_seed(0)
    first_frame = batch.obs[:, :1]
    with_goal = model.act_planned(first_frame, batch.goal, model.plan(first_frame, batch.goal, generator), 0)
    goal_removed = model.act_planned(first_frame, None, model.plan(first_frame, None, generator), 0)
    assert (with_goal - target).pow(2).mean() < 0.3 * (goal_removed - target).pow(2).mean()
