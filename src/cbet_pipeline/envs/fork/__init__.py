"""The fork road, the paper's CARLA experiment on highway-env: road, env, scripted driver and
collection (`road`, `env`, `driver`, `collect`), described for the stages in `description`.

Importing it registers the environment with Gymnasium as `ENV_ID`.
"""

import gymnasium as gym

from cbet_pipeline.envs.fork.env import ENV_ID

if ENV_ID not in gym.registry:
    gym.register(id=ENV_ID, entry_point="cbet_pipeline.envs.fork.env:ForkRoadEnv", max_episode_steps=None)

__all__ = ["ENV_ID"]
