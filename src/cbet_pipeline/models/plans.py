"""What the hierarchical baselines (relay imitation; Play-LMP's latent plans next) share: a plan
held over several steps, and goals read out of the observation window.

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
