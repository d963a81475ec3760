"""Multimodal block pushing: scene, environment and scripted play agent (`env`, `scene`,
`play_agent`, `collect`), described for the stages in `description`.

Importing it registers the environment with Gymnasium as `ENV_ID`.
"""

import gymnasium as gym

from cbet_pipeline.envs.blockpush.env import ENV_ID

if ENV_ID not in gym.registry:
    gym.register(
        id=ENV_ID,
        entry_point="cbet_pipeline.envs.blockpush.env:BlockPushMultimodalEnv",
        max_episode_steps=None,  # the env truncates itself at config.max_episode_steps
    )

__all__ = ["ENV_ID"]
