"""A Minari dataset in FrankaKitchen-v1's own layout (the paper's D4RL/kitchen datasets: a Dict
observation of the 59-D `observation` and per-task `achieved_goal` / `desired_goal`), written
with minari itself from real recorded kitchen episodes."""

from __future__ import annotations

import os
from pathlib import Path

import gymnasium as gym
import minari
import numpy as np
from minari.data_collector import EpisodeBuffer

from cbet_pipeline.envs.kitchen.env import TASK_GOALS, TASK_QPOS
from cbet_pipeline.envs.kitchen.formats import minari_observation
from cbet_pipeline.recording import RawEpisode

TASKS_TO_COMPLETE = ("microwave", "kettle", "light switch", "slide cabinet")  # D4RL's mixed/partial tasks


def write_franka_kitchen_minari(episodes: list[RawEpisode], datasets_path: Path, dataset_id: str) -> Path:
    buffers = []
    for i, e in enumerate(episodes):
        qpos, n = e.state[:, 30:60].astype(np.float64), len(e.state)
        obs = {"observation": minari_observation(e.state).astype(np.float64),
               "achieved_goal": {t: qpos[:, list(TASK_QPOS[t])] for t in TASKS_TO_COMPLETE},
               "desired_goal": {t: np.tile(TASK_GOALS[t], (n, 1)) for t in TASKS_TO_COMPLETE}}  # fmt: skip
        buffers.append(EpisodeBuffer(id=i, seed=int(e.metadata["seed"]), observations=obs,
                                     actions=e.action[:-1].astype(np.float64), rewards=np.zeros(n - 1),
                                     terminations=np.zeros(n - 1, bool), truncations=np.zeros(n - 1, bool),
                                     infos={}))  # fmt: skip
    goal = gym.spaces.Dict({t: gym.spaces.Box(-np.inf, np.inf, (len(TASK_QPOS[t]),), np.float64)
                            for t in TASKS_TO_COMPLETE})  # fmt: skip
    space = gym.spaces.Dict({"observation": gym.spaces.Box(-np.inf, np.inf, (59,), np.float64),
                             "achieved_goal": goal, "desired_goal": goal})  # fmt: skip
    before = os.environ.get("MINARI_DATASETS_PATH")
    os.environ["MINARI_DATASETS_PATH"] = str(datasets_path)
    try:
        minari.create_dataset_from_buffers(dataset_id, buffers, observation_space=space,
                                           action_space=gym.spaces.Box(-1.0, 1.0, (9,), np.float64),
                                           algorithm_name="scripted play", author="tests", author_email="n/a",
                                           code_permalink="n/a", description="tests", data_format="hdf5")  # fmt: skip
    finally:
        os.environ.pop("MINARI_DATASETS_PATH") if before is None else os.environ.update(
            MINARI_DATASETS_PATH=before
        )
    return datasets_path / dataset_id
