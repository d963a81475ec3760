"""The hierarchical baselines' two pieces that could silently fail: relay imitation's subgoal head
picks one of the subgoals play reached, not their average (the unimodal-MSE pitfall), and the
policy holds a planning model's plan for `replan_every` steps, per env slot."""

from __future__ import annotations

import numpy as np
import torch

from cbet_pipeline.data.windows import Batch, Normalizer
from cbet_pipeline.models.relay import Relay, RelayConfig
from cbet_pipeline.policy import Policy


def test_the_subgoal_head_picks_a_mode_not_the_average():
    torch.manual_seed(0)
    n, window, dim = 256, 4, 2
    obs = torch.zeros(n, window, dim)
    side = torch.where(torch.arange(n) % 2 == 0, 1.0, -1.0)  # half the play went left, half right
    obs[:, 1:, 0] = side[:, None] * torch.arange(1, window)[None] / (window - 1)
    obs[:, :, 1] = torch.randn(n, window) * 0.3  # a second dimension, spread but uninformative
    goal = torch.zeros(n, 1, dim)  # the same far goal for both
    zeros = torch.zeros(n, dtype=torch.long)
    batch = Batch(obs=obs, actions=torch.zeros(n, window, 1), action_bins=torch.zeros(n, window, dtype=torch.long),
                  goal=goal, labels=None, start=zeros, goal_start=zeros)  # fmt: skip
    model = Relay(RelayConfig(obs_dim=dim, action_dim=1, window=window, high_horizon=10**6, hidden=64, mixtures=2,
                              action_loss_scale=1.0))  # fmt: skip
    optimiser = torch.optim.Adam(model.parameters(), lr=3e-3)
    for _ in range(300):
        optimiser.zero_grad()
        model.losses(batch)["loss"].backward()
        optimiser.step()
    subgoals = model.plan(obs[:8, :1], goal[:8], torch.Generator().manual_seed(0))[
        :, 0
    ]  # from the start state
    assert (
        (subgoals.abs() > 0.8).all() and (subgoals > 0).any() and (subgoals < 0).any()
    )  # both modes, no average


def test_the_policy_holds_each_slots_plan_for_replan_every_steps():
    torch.manual_seed(0)
    model = Relay(RelayConfig(obs_dim=2, action_dim=1, window=3, high_horizon=10, replan_every=3, hidden=8))
    policy = Policy(
        model, Normalizer(np.zeros(2, np.float32), np.ones(2, np.float32)), np.zeros((1, 1), np.float32)
    )
    planned: list[int] = []
    plan = model.plan
    model.plan = lambda history, goal, generator=None: (
        planned.append(len(history)) or plan(history, goal, generator)
    )
    policy.reset(3)
    goals = np.zeros((3, 2), np.float32)
    for step in range(7):
        active = np.array([True, True, step < 4])  # the third env's episode ends after four steps
        policy.act_batch(np.full((3, 2), step, np.float32), goals, active=active)
    assert planned == [3, 3, 2]  # steps 0, 3 and 6; at 6 the finished env is not replanned
    held = policy._plans.clone()
    policy.act_batch(np.full((3, 2), 7, np.float32), goals)
    torch.testing.assert_close(policy._plans, held)  # step 7: between plans, the plans stand
