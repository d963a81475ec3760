"""GTI's goal network is what steers its low level: trained on a fixed batch whose actions
depend only on the frame H steps ahead, the policy given that frame as its goal acts far better
than with the goal removed (the prior's code), and the loss logs what shows a collapsed posterior."""

from __future__ import annotations

import torch

from cbet_pipeline.data.windows import Batch
from cbet_pipeline.models.gti import GTI, GTIConfig


def fixed_batch(n: int = 128, dim: int = 4, window: int = 2) -> Batch:
    g = torch.Generator().manual_seed(0)
    obs = torch.randn(n, window, dim, generator=g)
    future = torch.randn(n, 1, dim, generator=g)
    actions = (future[:, :, :2] - obs[:, -1:, :2]).expand(n, window, 2).contiguous()  # head for the future
    zeros = torch.zeros(n, dtype=torch.long)
    return Batch(obs=obs, actions=actions, action_bins=torch.zeros(n, window, dtype=torch.long), goal=future,
                 labels=None, start=zeros, goal_start=zeros, future_goal=future)  # fmt: skip


def test_the_goal_code_steers_the_low_level_on_a_fixed_batch():
    torch.manual_seed(0)
    config = GTIConfig(obs_dim=4, action_dim=2, window=2, n_layer=1, n_head=2, n_embd=32, vae_hidden=64,
                       dropout=0.0, action_loss_scale=1.0)  # fmt: skip
    model = GTI(config)
    batch = fixed_batch()
    optimiser = torch.optim.Adam(model.parameters(), lr=3e-3)
    first = model.losses(batch)
    assert {"reconstruction", "kl", "action_loss"} <= set(first)
    for _ in range(150):
        optimiser.zero_grad()
        model.losses(batch)["loss"].backward()
        optimiser.step()
    last = model.losses(batch)
    assert last["loss"] < 0.5 * first["loss"] and last["kl"] > 1.0  # the posterior carries the future
    model.eval()
    target = batch.actions[:, -1]
    with_goal = (model.act(batch.obs, batch.future_goal) - target).pow(2).mean()
    goal_removed = (model.act(batch.obs, None) - target).pow(2).mean()
    assert with_goal < 0.3 * goal_removed
