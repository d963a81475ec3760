"""A trained C-BeT as a policy: load it, reset it, ask it for actions given a goal.

    policy = Policy.load("data/06_models/blockpush/cbet")      # or "models:/cbet-blockpush/1"
    policy.reset()
    action = policy.act(observation, goal)                      # goal: [G, obs_dim] or [obs_dim]
    actions = policy.act_batch(observations, goals)             # N environments at once

The policy keeps its own history of the last T observations per environment, normalises
and masks observations and goals exactly as in training, and samples from the bin
distribution at its temperature (1 by default, as the authors do).

A model folder holds `config.json` (the model config, normaliser, bin centres, policy
settings) and `model.pt` (a state dict of tensors, loaded with `weights_only=True`).
"""

from cbet_pipeline.policy.state import Policy
from cbet_pipeline.policy.visual import VisualPolicy, load_policy

__all__ = ["Policy", "VisualPolicy", "load_policy"]
