"""Goal sets: end states of recorded episodes that a goal-conditioned policy is asked to reach.

A goal is the last `goal_length` states of an episode whose blocks ended in distinct
targets. It keeps the episode's env seed, so a rollout can start from the very layout the
goal was recorded in, and everything is saved to JSON so every metric can be traced back
to the episodes it came from.
"""

from __future__ import annotations

import dataclasses
import json
import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa

from cbet_pipeline.data.tables import TRAIN, VALIDATION, column_to_numpy
from cbet_pipeline.envs.blockpush.env import OBS_DIM, blocks_in_targets
from cbet_pipeline.envs.blockpush.play_agent import mode_of

log = logging.getLogger(__name__)

GOAL_SET_FORMAT = "cbet-goal-set/1"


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
    valid = (final >= 0).all(axis=-1) & (final[:, 0] != final[:, 1])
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


@dataclass
class GoalSet:
    """K goals as parallel arrays; row k of every field belongs to goal k."""

    split: str
    episode_index: np.ndarray  # [K] int64
    episode_name: list[str]
    seed: np.ndarray  # [K] int64: env seed reproducing the goal episode's layout
    states: np.ndarray  # [K, G, 16] float32: the episode's last G states
    block_target: np.ndarray  # [K, 2] int64: target index of each block in the goal
    mode: np.ndarray  # [K] int64: mode the goal episode played out (see achieved_modes)
    initial_state: np.ndarray  # [K, 16] float32: the episode's first recorded state
    selection_seed: int = 0

    def __post_init__(self) -> None:
        self.episode_index = np.asarray(self.episode_index, dtype=np.int64).reshape(-1)
        self.seed = np.asarray(self.seed, dtype=np.int64).reshape(-1)
        self.states = np.asarray(self.states, dtype=np.float32)
        self.block_target = np.asarray(self.block_target, dtype=np.int64).reshape(-1, 2)
        self.mode = np.asarray(self.mode, dtype=np.int64).reshape(-1)
        self.initial_state = np.asarray(self.initial_state, dtype=np.float32).reshape(-1, OBS_DIM)
        self.episode_name = [str(n) for n in self.episode_name]
        k = len(self.episode_index)
        if self.states.ndim != 3 or self.states.shape[0] != k or self.states.shape[2] != OBS_DIM:
            raise ValueError(f"states must be [{k}, G, {OBS_DIM}], got {self.states.shape}")
        sizes = {len(self.episode_name), len(self.seed), len(self.block_target), len(self.mode),
                 len(self.initial_state)}  # fmt: skip
        if sizes != {k}:
            raise ValueError(f"goal set fields disagree on the number of goals: {sizes | {k}}")

    def __len__(self) -> int:
        return len(self.episode_index)

    @property
    def goal_length(self) -> int:
        return int(self.states.shape[1])

    def last_frames(self, goal_length: int) -> GoalSet:
        """The same goals with only their last `goal_length` frames (for a policy that takes fewer)."""
        if not 1 <= goal_length <= self.goal_length:
            raise ValueError(f"goal set has {self.goal_length} frames per goal, asked for {goal_length}")
        return dataclasses.replace(self, states=self.states[:, self.goal_length - goal_length :])

    @property
    def final_state(self) -> np.ndarray:
        """[K, 16]: the last state of each goal, where the blocks must end up."""
        return self.states[:, -1]

    # ----------------------------------------------------------------- JSON
    def to_dict(self) -> dict:
        """Plain lists only: float32 values survive the float64 JSON round trip exactly."""
        return {
            "format": GOAL_SET_FORMAT,
            "split": self.split,
            "goal_length": self.goal_length,
            "selection_seed": int(self.selection_seed),
            "goals": [
                {
                    "episode_index": int(self.episode_index[k]),
                    "episode_name": self.episode_name[k],
                    "seed": int(self.seed[k]),
                    "block_target": self.block_target[k].tolist(),
                    "mode": int(self.mode[k]),
                    "initial_state": self.initial_state[k].tolist(),
                    "states": self.states[k].tolist(),
                }
                for k in range(len(self))
            ],
        }

    @classmethod
    def from_dict(cls, d: dict) -> GoalSet:
        if d.get("format") != GOAL_SET_FORMAT:
            raise ValueError(f"not a goal set: format {d.get('format')!r}, expected {GOAL_SET_FORMAT!r}")
        goals = d["goals"]
        g = int(d["goal_length"])
        return cls(
            split=str(d["split"]),
            episode_index=np.array([x["episode_index"] for x in goals], dtype=np.int64),
            episode_name=[x["episode_name"] for x in goals],
            seed=np.array([x["seed"] for x in goals], dtype=np.int64),
            states=np.array([x["states"] for x in goals], dtype=np.float32).reshape(len(goals), g, OBS_DIM),
            block_target=np.array([x["block_target"] for x in goals], dtype=np.int64).reshape(-1, 2),
            mode=np.array([x["mode"] for x in goals], dtype=np.int64),
            initial_state=np.array([x["initial_state"] for x in goals], dtype=np.float32).reshape(
                -1, OBS_DIM
            ),
            selection_seed=int(d.get("selection_seed", 0)),
        )

    def save(self, path: str | Path) -> Path:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(self.to_dict(), indent=1))
        return path

    @classmethod
    def load(cls, path: str | Path) -> GoalSet:
        path = Path(path)
        try:
            return cls.from_dict(json.loads(path.read_text()))
        except (KeyError, TypeError, json.JSONDecodeError) as err:
            raise ValueError(f"{path}: not a readable goal set ({err!r})") from err


def build_goal_set(
    steps: pa.Table,
    episodes: pa.Table,
    split: str,
    num_goals: int,
    goal_length: int = 3,
    seed: int = 0,
) -> GoalSet:
    """Up to `num_goals` goals from episodes of `split` that ended with both blocks in distinct targets.

    Candidates are drawn as a seeded permutation, so a larger `num_goals` with the same seed
    extends a smaller set instead of replacing it. Episodes shorter than `goal_length` or
    without an env seed cannot serve as goals and are skipped.
    """
    if split not in (TRAIN, VALIDATION):
        raise ValueError(f"split must be {TRAIN!r} or {VALIDATION!r}, got {split!r}")
    if num_goals < 1 or goal_length < 1:
        raise ValueError(f"num_goals and goal_length must be >= 1, got {num_goals}, {goal_length}")
    state = column_to_numpy(steps, "state")
    first = episodes.column("first_row").to_numpy().astype(np.int64)
    length = episodes.column("length").to_numpy().astype(np.int64)
    if len(first) and (first.min() < 0 or (first + length).max() > len(state)):
        raise ValueError("episodes table points past the end of the steps table")
    step_episode = steps.column("episode_index").to_numpy()
    episode_index = episodes.column("episode_index").to_numpy().astype(np.int64)
    bad = np.flatnonzero(step_episode[first[length > 0]] != episode_index[length > 0])
    if len(bad):
        raise ValueError(f"steps and episodes tables disagree for episodes {episode_index[bad][:5].tolist()}")

    env_seed = episodes.column("seed").to_numpy(zero_copy_only=False)
    has_seed = ~np.isnan(env_seed.astype(np.float64))
    in_split = np.asarray(episodes.column("split").to_pylist()) == split
    long_enough = length >= max(goal_length, 1)
    last = state[np.clip(first + length - 1, 0, max(len(state) - 1, 0))]
    final_bt = blocks_in_targets(last)
    solved = (final_bt >= 0).all(axis=-1) & (final_bt[:, 0] != final_bt[:, 1])
    unseeded = in_split & long_enough & solved & ~has_seed
    if unseeded.any():
        log.warning("%d solved %s episodes have no env seed and cannot be goals", unseeded.sum(), split)
    candidates = np.flatnonzero(in_split & long_enough & solved & has_seed)
    if len(candidates) == 0:
        raise ValueError(f"no {split} episode ends with both blocks in distinct targets: no goals")
    if len(candidates) < num_goals:
        log.warning("only %d %s goal candidates for %d goals requested", len(candidates), split, num_goals)
    chosen = np.random.default_rng(seed).permutation(candidates)[:num_goals]

    goal_states = np.stack([state[first[e] + length[e] - goal_length : first[e] + length[e]] for e in chosen])
    # The mode needs the whole episode: pad to a common length by repeating the last state.
    t_max = int(length[chosen].max())
    rows = first[chosen, None] + np.minimum(np.arange(t_max)[None, :], length[chosen, None] - 1)
    names = episodes.column("episode_name").to_pylist()
    return GoalSet(
        split=split,
        episode_index=episode_index[chosen],
        episode_name=[names[e] for e in chosen],
        seed=env_seed[chosen].astype(np.int64),
        states=goal_states,
        block_target=final_bt[chosen],
        mode=achieved_modes(state[rows]),
        initial_state=state[first[chosen]],
        selection_seed=seed,
    )
