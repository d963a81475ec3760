"""Franka Kitchen as a dataset: what every stage needs to know about it, in one object."""

from __future__ import annotations

import dataclasses
import functools

from cbet_pipeline.envs.collection import collect_from_params
from cbet_pipeline.envs.kitchen.collect import (
    COMBINATIONS,
    CollectConfig,
    collect_play_dataset,
    feasible_orders,
    scripted_play,
)
from cbet_pipeline.envs.kitchen.env import (
    ACTION_NAMES,
    COMPLETION_THRESHOLD,
    ENV_ID,
    KITCHEN_VIEWS,
    OBS_DIMS,
    QPOS_DIMS,
    ROBOT_JOINTS,
    STATE_NAMES,
    TASKS,
    KitchenConfig,
    KitchenEnv,
    goal_state_of_tasks,
    task_completion,
)
from cbet_pipeline.envs.kitchen.formats import import_episode
from cbet_pipeline.envs.kitchen.metrics import (
    TASK_NAMES,
    goal_score,
    is_goal,
    is_goal_of_any_length,
    outcome_metrics,
    tasks_label,
)
from cbet_pipeline.envs.kitchen.play_agent import PlayAgentConfig
from cbet_pipeline.envs.kitchen.plots import plot_play
from cbet_pipeline.envs.kitchen.protocol import PAPER_GOAL_KINDS, paper_method_tables, paper_tables
from cbet_pipeline.envs.kitchen.render import goal_video
from cbet_pipeline.envs.task import DatasetDescription, EvaluationProtocol, Simulator

# The paper's real-robot tasks in this kitchen: the knobs (either burner), the oven door (the
# hinge cabinet), the microwave door and the pot (the kettle).
VISUAL_KITCHEN_TASKS = ("bottom burner", "top burner", "hinge cabinet", "microwave", "kettle")
VISUAL_TASK_JOINTS = (11, 15, 21, 22, 23, 24)  # of qpos, from TASK_QPOS
ARM_JOINT_DIMS = tuple(range(7))  # the robot's seven arm joints, as the env observes them (noisy)


def make_env(camera_size: int, cameras: tuple[str, ...], max_steps: int, distractors: int = 0) -> KitchenEnv:
    config = KitchenConfig(max_episode_steps=max_steps, distractors=distractors)
    return KitchenEnv(config, camera_size=camera_size, cameras=cameras)


# The four-task combinations the scripted agent can play in some order: goals by outcome.
PLAYABLE_TASK_SETS = tuple(
    tuple(int(task in combination) for task in TASKS)
    for combination in COMBINATIONS
    if feasible_orders(combination)
)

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
    achieved_goal_dims=OBS_DIMS[len(ROBOT_JOINTS) :],  # the objects' joints, not the arm's
    goal_reached_distance=COMPLETION_THRESHOLD,  # the env's task threshold, over all objects at once
    goal_rule="random_future",
    goal_from_outcome=goal_state_of_tasks,
    playable_outcomes=PLAYABLE_TASK_SETS,
    outcome_label=tasks_label,
    evaluation=EvaluationProtocol(num_goals=20, rollouts_per_goal=5, max_steps=600),
    plot_play=plot_play,
    simulator=Simulator(
        env_id=ENV_ID,
        control_hz=12.5,
        make_env=make_env,
        goal_video=goal_video,
        collect=collect,
        scripted_play=scripted_play,
        env_options=("distractors",),  # the paper's objects added at evaluation only
    ),
    import_episode=import_episode,
)


# The paper's real-robot experiment (section 5) in this kitchen: two cameras facing the kitchen
# and the arm's joint angles, no object state, play of one to four of VISUAL_KITCHEN_TASKS.
KITCHEN_VISUAL = dataclasses.replace(
    KITCHEN,
    name="kitchen_visual",
    cameras=tuple(KITCHEN_VIEWS),
    proprio_dims=ARM_JOINT_DIMS,  # as (sin, cos), repeated to weigh like the images (encode's proprio_repeat)
    proprio_encoding="angle",
    is_goal=is_goal_of_any_length,
    # what a frame's nearest neighbour must agree on: the joint each task moves (the burners'
    # knobs, the hinge cabinet's right door, the microwave's door, the kettle's x and y)
    probe_dims=tuple(QPOS_DIMS[0] + j for j in VISUAL_TASK_JOINTS),
    probe_point_size=1,
    # the paper's single-task (Table 4) and long-horizon (Table 5) conditionals, from recorded sequences
    goal_kinds=PAPER_GOAL_KINDS,
    kind_tables=paper_tables,
    method_kind_tables=paper_method_tables,
    evaluation=EvaluationProtocol(num_goals=16, rollouts_per_goal=5, max_steps=600),
    import_episode=None,  # only our own camera recordings
    goal_from_outcome=None,  # its goals are camera frames, which no outcome alone draws
    playable_outcomes=(),
)
