"""Franka Kitchen as a dataset: what every stage needs to know about it, in one object."""

from __future__ import annotations

import functools

from cbet_pipeline.envs.collection import collect_from_params
from cbet_pipeline.envs.kitchen.collect import (
    CollectConfig,
    collect_play_dataset,
    scripted_play,
)
from cbet_pipeline.envs.kitchen.env import (
    ACTION_NAMES,
    ENV_ID,
    OBS_DIMS,
    STATE_NAMES,
    KitchenConfig,
    KitchenEnv,
    task_completion,
)
from cbet_pipeline.envs.kitchen.formats import import_episode
from cbet_pipeline.envs.kitchen.metrics import TASK_NAMES, goal_score, is_goal, outcome_metrics
from cbet_pipeline.envs.kitchen.play_agent import PlayAgentConfig
from cbet_pipeline.envs.kitchen.plots import plot_play
from cbet_pipeline.envs.kitchen.render import goal_video
from cbet_pipeline.envs.task import DatasetDescription, EvaluationProtocol, Simulator


def make_env(camera_size: int, cameras: tuple[str, ...], max_steps: int) -> KitchenEnv:
    return KitchenEnv(KitchenConfig(max_episode_steps=max_steps), camera_size=camera_size, cameras=cameras)


# scripted play from the `collect` parameters (the agent's in their `agent` block)
collect = functools.partial(
    collect_from_params, config_cls=CollectConfig, agent_cls=PlayAgentConfig, run=collect_play_dataset
)


KITCHEN = DatasetDescription(
    name="kitchen",
    state_names=STATE_NAMES,
    action_names=ACTION_NAMES,
    outcome_names=TASK_NAMES,
    max_score=4.0,
    outcomes=task_completion,
    goal_scores=goal_score,
    is_goal=is_goal,
    outcome_once_reached=True,  # a task completed stays completed, as the env counts it
    outcome_metrics=outcome_metrics,
    policy_state_dims=OBS_DIMS,  # the env's noisy observation; the true qpos and qvel are for replay only
    goal_dims=OBS_DIMS,
    goal_rule="random_future",
    evaluation=EvaluationProtocol(num_goals=20, rollouts_per_goal=5, max_steps=600),
    plot_play=plot_play,
    simulator=Simulator(
        env_id=ENV_ID,
        control_hz=12.5,
        make_env=make_env,
        goal_video=goal_video,
        collect=collect,
        scripted_play=scripted_play,
    ),
    import_episode=import_episode,
)
