"""The fork road as a dataset: what every stage needs to know about it, in one object."""

from __future__ import annotations

import functools

from cbet_pipeline.envs.collection import collect_from_params
from cbet_pipeline.envs.fork.collect import CollectConfig, collect_play_dataset, scripted_play
from cbet_pipeline.envs.fork.driver import DriverConfig
from cbet_pipeline.envs.fork.env import (
    ACTION_NAMES,
    CAMERA_NAMES,
    ENV_ID,
    HEADING,
    SPEED,
    STATE_NAMES,
    ForkRoadConfig,
    ForkRoadEnv,
    X,
    Y,
)
from cbet_pipeline.envs.fork.metrics import (
    OUTCOME_NAMES,
    goal_area_window_end,
    goal_score,
    is_goal,
    outcomes,
    route_of,
    route_window_end,
)
from cbet_pipeline.envs.fork.plots import draw_rollout, plot_play
from cbet_pipeline.envs.fork.render import goal_video
from cbet_pipeline.envs.fork.road import ROUTE_NAMES
from cbet_pipeline.envs.task import DatasetDescription, EvaluationProtocol, GoalKind, Simulator


def make_env(camera_size: int, cameras: tuple[str, ...], max_steps: int) -> ForkRoadEnv:
    return ForkRoadEnv(camera_size=camera_size, cameras=cameras or CAMERA_NAMES,
                       config=ForkRoadConfig(max_episode_steps=max_steps))  # fmt: skip


# scripted driving from the `collect` parameters (the driver's in their `agent` block)
collect = functools.partial(
    collect_from_params, config_cls=CollectConfig, agent_cls=DriverConfig, run=collect_play_dataset
)


FORK = DatasetDescription(
    name="fork",
    state_names=STATE_NAMES,
    action_names=ACTION_NAMES,
    outcome_names=OUTCOME_NAMES,
    max_score=1.0,
    outcomes=outcomes,
    goal_scores=goal_score,
    is_goal=is_goal,
    outcome_once_reached=True,  # a route driven stays driven; leaving the road once ends the episode
    cameras=CAMERA_NAMES,
    # Camera only, as the paper's CARLA policy. A frame does not show the speed (ridge probe R2
    # -0.04), but the speed beside it (encode `proprio_indices: [3]`, linear) made the policy
    # ignore its goal (docs/results.md).
    proprio_dims=(),
    policy_state_dims=(X, Y, HEADING, SPEED),  # a state policy sees the car's pose, never the route flags
    goal_dims=(X, Y),
    goal_reached_distance=5.0,  # metres: within a lane's width or so of the goal position
    mode_names=ROUTE_NAMES,
    achieved_modes=route_of,
    goal_rule="random_future",
    probe_dims=(X, Y),
    # The authors' CARLA protocol: a goal shows a route (a frame on one branch), or, every third
    # goal, the shared goal area, where either route is valid.
    goal_kinds=(
        GoalKind("route", share=2, window_end=route_window_end),
        GoalKind("goal_area", share=1, window_end=goal_area_window_end),
    ),
    evaluation=EvaluationProtocol(num_goals=60, rollouts_per_goal=2, max_steps=350),
    draw_rollout=draw_rollout,
    plot_play=plot_play,
    simulator=Simulator(
        env_id=ENV_ID,
        control_hz=ForkRoadConfig().control_hz,
        make_env=make_env,
        goal_video=goal_video,
        collect=collect,
        scripted_play=scripted_play,
    ),
)
