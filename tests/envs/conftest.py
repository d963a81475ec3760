"""Fixtures shared by the simulator tests: real MuJoCo recordings, made once per session."""

from __future__ import annotations

from pathlib import Path

import pytest

from cbet_pipeline.envs.kitchen.collect import CollectConfig, Plan, record_episode
from cbet_pipeline.envs.kitchen.env import KitchenEnv


@pytest.fixture(scope="session")
def kitchen_recording(tmp_path_factory) -> Path:
    """Two recorded kitchen episodes (a short plan each); the second's combination is held out."""
    root = tmp_path_factory.mktemp("kitchen") / "raw"
    config = CollectConfig(max_steps=260)
    env = KitchenEnv()
    try:
        record_episode(
            env, root / "episode_000000", 7, Plan(("microwave", "light switch"), heldout=False), config
        )
        record_episode(env, root / "episode_000001", 8, Plan(("slide cabinet",), heldout=True), config)
    finally:
        env.close()
    return root
