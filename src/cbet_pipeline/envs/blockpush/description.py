"""Block push as a dataset: what every stage needs to know about it, in one object."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from cbet_pipeline.envs.blockpush.collect import CollectConfig, collect_play_dataset
from cbet_pipeline.envs.blockpush.env import (
    CAMERA_NAMES,
    ENV_ID,
    OBS_BLOCKS_XY,
    OBS_DIM,
    OBS_NAMES,
    OBS_TARGET0,
    OBS_TARGET1,
    BlockPushConfig,
    BlockPushMultimodalEnv,
    blocks_in_targets,
    goal_score,
)
from cbet_pipeline.envs.blockpush.play_agent import MODE_NAMES, PlayAgentConfig, mode_of
from cbet_pipeline.envs.blockpush.plots import draw_rollout, plot_play
from cbet_pipeline.envs.blockpush.render import goal_video
from cbet_pipeline.envs.collection import collect_from_params
from cbet_pipeline.envs.task import DatasetDescription, EvaluationProtocol, Simulator


def solved(block_target: np.ndarray) -> np.ndarray:
    """[N] bool: both blocks sit in distinct targets (an episode ending so can be a goal)."""
    block_target = np.asarray(block_target)
    return (block_target >= 0).all(axis=-1) & (block_target[..., 0] != block_target[..., 1])


def achieved_modes(states: np.ndarray) -> np.ndarray:
    """The mode each state sequence ends up in, or -1 (vectorised over `states[N, T, 16]`).

    Rule (used for goals and rollouts alike): a mode exists only when the *final* state has
    both blocks in distinct targets. The first block is the one that first entered its
    final target (an earlier visit counts even if the block slipped out again); on a tie
    (both in the same step) block 0 counts as first. The mode id then follows `mode_of`.
    Sequences shorter than T may be padded by repeating their last state: that changes
    neither the first-entry steps nor the final assignment.
    """
    states = np.asarray(states)
    if states.ndim != 3 or states.shape[-1] != OBS_DIM or states.shape[1] == 0:
        raise ValueError(f"states must be [N, T>0, {OBS_DIM}], got {states.shape}")
    block_target = blocks_in_targets(states)  # [N, T, 2]
    final = block_target[:, -1]  # [N, 2]
    valid = solved(final)
    hit = block_target == final[:, None, :]  # [N, T, 2]: block sits in its final target
    first_entry = hit.argmax(axis=1)  # [N, 2]; the final step always hits where valid
    first_block = (first_entry[:, 1] < first_entry[:, 0]).astype(int)
    return np.array(
        [
            mode_of((int(b), 1 - int(b)), (int(t[0]), int(t[1]))) if ok else -1
            for b, t, ok in zip(first_block, final, valid, strict=True)
        ],
        dtype=np.int64,
    )


def blocks_at_targets(block_target: np.ndarray, start: np.ndarray) -> np.ndarray:
    """[N, 16] states with each block at the centre of its target (`block_target` [N, 2]; -1
    leaves a block where `start` has it) and everything else as in `start`: a goal by outcome."""
    block_target, states = np.asarray(block_target), np.array(start, dtype=np.float32, copy=True)
    targets = np.stack([states[:, OBS_TARGET0][:, :2], states[:, OBS_TARGET1][:, :2]], axis=1)  # [N, 2, 2]
    for block in (0, 1):
        chosen = block_target[:, block]
        xy = OBS_BLOCKS_XY[2 * block : 2 * block + 2]
        moved = chosen >= 0
        states[np.ix_(moved, xy)] = targets[moved, chosen[moved]]
    return states


def make_env(camera_size: int, cameras: tuple[str, ...], max_steps: int) -> BlockPushMultimodalEnv:
    config = dataclasses.replace(BlockPushConfig(), max_episode_steps=max_steps)
    return BlockPushMultimodalEnv(camera_size=camera_size, cameras=cameras or ("overhead",), config=config)


# scripted play from the `collect` parameters (the agent's in their `agent` block)
collect = functools.partial(
    collect_from_params, config_cls=CollectConfig, agent_cls=PlayAgentConfig, run=collect_play_dataset
)


BLOCKPUSH = DatasetDescription(
    name="blockpush",
    state_names=OBS_NAMES,
    action_names=("effector_dx", "effector_dy"),
    outcome_names=("block0_target", "block1_target"),
    max_score=1.0,
    outcomes=blocks_in_targets,
    goal_scores=goal_score,
    is_goal=solved,
    cameras=CAMERA_NAMES,
    proprio_dims=(6, 7),  # no joints: the effector's x, y stand in for them
    policy_state_dims=tuple(range(10)),  # the targets' poses are zeroed, as the authors do
    goal_dims=tuple(int(d) for d in OBS_BLOCKS_XY),  # goals: the blocks' xy only
    goal_reached_distance=0.05,  # both blocks' xy within 5 cm (a target's radius) of the goal's
    mode_names=MODE_NAMES,
    achieved_modes=achieved_modes,
    goal_rule="episode_end",
    goal_from_outcome=blocks_at_targets,
    playable_outcomes=((0, 1), (1, 0)),  # each block in a target of its own
    probe_dims=tuple(int(d) for d in OBS_BLOCKS_XY),
    evaluation=EvaluationProtocol(num_goals=50, rollouts_per_goal=2, max_steps=300),
    draw_rollout=draw_rollout,
    plot_play=plot_play,
    simulator=Simulator(
        env_id=ENV_ID,
        control_hz=BlockPushConfig().control_hz,
        make_env=make_env,
        goal_video=goal_video,
        collect=collect,
    ),
)
