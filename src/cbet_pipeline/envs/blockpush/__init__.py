"""Multimodal block pushing: scene, environment and scripted play agent."""

from cbet_pipeline.envs.blockpush.env import (
    CAMERA_NAMES,
    OBS_DIM,
    OBS_NAMES,
    BlockPushConfig,
    BlockPushMultimodalEnv,
    blocks_in_targets,
    goal_score,
    score_from_assignment,
)

__all__ = [
    "CAMERA_NAMES",
    "OBS_DIM",
    "OBS_NAMES",
    "BlockPushConfig",
    "BlockPushMultimodalEnv",
    "blocks_in_targets",
    "goal_score",
    "score_from_assignment",
]
