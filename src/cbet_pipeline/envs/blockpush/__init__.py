"""Multimodal block pushing: scene, environment and scripted play agent.

Importing it registers the environment with Gymnasium as `ENV_ID`.
"""

import gymnasium as gym

from cbet_pipeline.envs.blockpush.env import (
    CAMERA_NAMES,
    ENV_ID,
    OBS_DIM,
    OBS_NAMES,
    BlockPushConfig,
    BlockPushMultimodalEnv,
    blocks_in_targets,
    goal_score,
    score_from_assignment,
)

if ENV_ID not in gym.registry:
    gym.register(
        id=ENV_ID,
        entry_point="cbet_pipeline.envs.blockpush.env:BlockPushMultimodalEnv",
        max_episode_steps=None,  # the env truncates itself at config.max_episode_steps
    )

__all__ = [
    "CAMERA_NAMES",
    "ENV_ID",
    "OBS_DIM",
    "OBS_NAMES",
    "BlockPushConfig",
    "BlockPushMultimodalEnv",
    "blocks_in_targets",
    "goal_score",
    "score_from_assignment",
]
