"""Simulators with the Gymnasium API; importing this package registers them."""

import gymnasium as gym

BLOCKPUSH_ENV_ID = "cbet_pipeline/BlockPushMultimodal-v0"

if BLOCKPUSH_ENV_ID not in gym.registry:
    gym.register(
        id=BLOCKPUSH_ENV_ID,
        entry_point="cbet_pipeline.envs.blockpush.env:BlockPushMultimodalEnv",
        max_episode_steps=None,  # the env truncates itself at config.max_episode_steps
    )

__all__ = ["BLOCKPUSH_ENV_ID"]
