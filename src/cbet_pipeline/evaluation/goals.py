"""Goal sets: end states of recorded episodes that a goal-conditioned policy is asked to reach.

A goal is the last `goal_length` states of an episode whose final outcome the dataset
description accepts as a goal (block push: both blocks in distinct targets). It keeps the
episode's env seed, so a rollout can start from the very layout the goal was recorded in,
and everything is saved to JSON so every metric can be traced back to the episodes it came
from.
"""

from __future__ import annotations

import dataclasses
import json
import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa

from cbet_pipeline.data.episodes import Episodes
from cbet_pipeline.data.tables import column_to_numpy
from cbet_pipeline.envs.task import DatasetDescription
from cbet_pipeline.files import write_text_atomic

log = logging.getLogger(__name__)

GOAL_SET_FORMAT = "cbet-goal-set/2"
_FORMATS = (GOAL_SET_FORMAT, "cbet-goal-set/1")  # /1 named the outcome "block_target" (block push only)


@dataclass
class GoalSet:
    """K goals as parallel arrays; row k of every field belongs to goal k."""

    split: str
    episode_index: np.ndarray  # [K] int64
    episode_name: list[str]
    seed: np.ndarray  # [K] int64: env seed reproducing the goal episode's layout
    states: np.ndarray  # [K, G, D] float32: the episode's last G states
    outcome: np.ndarray  # [K, A] int64: the final state's outcome (block push: each block's target)
    mode: np.ndarray  # [K] int64: mode the goal episode played out, -1 for a dataset without modes
    initial_state: np.ndarray  # [K, D] float32: the episode's first recorded state
    selection_seed: int = 0
    first_reached: np.ndarray | None = None  # [K, A] int64: step of the episode at which each outcome column was reached

    def __post_init__(self) -> None:
        self.episode_index = np.asarray(self.episode_index, dtype=np.int64).reshape(-1)
        self.seed = np.asarray(self.seed, dtype=np.int64).reshape(-1)
        self.states = np.asarray(self.states, dtype=np.float32)
        k = len(self.episode_index)
        if self.states.ndim != 3 or self.states.shape[0] != k:
            raise ValueError(f"states must be [{k}, G, D], got {self.states.shape}")
        self.outcome = np.asarray(self.outcome, dtype=np.int64).reshape(k, -1)
        self.mode = np.asarray(self.mode, dtype=np.int64).reshape(-1)
        self.initial_state = np.asarray(self.initial_state, dtype=np.float32).reshape(-1, self.state_dim)
        self.episode_name = [str(n) for n in self.episode_name]
        if self.first_reached is not None:
            self.first_reached = np.asarray(self.first_reached, dtype=np.int64).reshape(self.outcome.shape)
        sizes = {len(self.episode_name), len(self.seed), len(self.outcome), len(self.mode),
                 len(self.initial_state)}  # fmt: skip
        if sizes != {k}:
            raise ValueError(f"goal set fields disagree on the number of goals: {sizes | {k}}")

    def __len__(self) -> int:
        return len(self.episode_index)

    @property
    def state_dim(self) -> int:
        return int(self.states.shape[2])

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
        """[K, D]: the last state of each goal, the outcome to reach."""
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
                    "outcome": self.outcome[k].tolist(),
                    "mode": int(self.mode[k]),
                    "initial_state": self.initial_state[k].tolist(),
                    "states": self.states[k].tolist(),
                    **({} if self.first_reached is None else {"first_reached": self.first_reached[k].tolist()}),
                }
                for k in range(len(self))
            ],
        }

    @classmethod
    def from_dict(cls, d: dict) -> GoalSet:
        if d.get("format") not in _FORMATS:
            raise ValueError(f"not a goal set: format {d.get('format')!r}, expected one of {_FORMATS}")
        goals = d["goals"]
        g = int(d["goal_length"])
        outcome_key = "outcome" if d["format"] == GOAL_SET_FORMAT else "block_target"
        dim = len(goals[0]["initial_state"]) if goals else 0
        return cls(
            split=str(d["split"]),
            episode_index=np.array([x["episode_index"] for x in goals], dtype=np.int64),
            episode_name=[x["episode_name"] for x in goals],
            seed=np.array([x["seed"] for x in goals], dtype=np.int64),
            states=np.array([x["states"] for x in goals], dtype=np.float32).reshape(len(goals), g, dim),
            outcome=np.array([x[outcome_key] for x in goals], dtype=np.int64).reshape(len(goals), -1),
            mode=np.array([x["mode"] for x in goals], dtype=np.int64),
            initial_state=np.array([x["initial_state"] for x in goals], dtype=np.float32).reshape(-1, dim),
            selection_seed=int(d.get("selection_seed", 0)),
            first_reached=(np.array([x["first_reached"] for x in goals], dtype=np.int64)
                           if goals and all("first_reached" in x for x in goals) else None),  # fmt: skip
        )

    def save(self, path: str | Path) -> Path:
        return write_text_atomic(path, json.dumps(self.to_dict(), indent=1))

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
    task: DatasetDescription,
    split: str,
    num_goals: int,
    goal_length: int = 3,
    seed: int = 0,
) -> GoalSet:
    """Up to `num_goals` goals from episodes of `split` whose final outcome `task.is_goal` accepts.

    Candidates are drawn as a seeded permutation, so a larger `num_goals` with the same seed
    extends a smaller set instead of replacing it. Episodes shorter than `goal_length` or
    without an env seed cannot serve as goals and are skipped.
    """
    view = Episodes.of(episodes)
    in_split = view.in_split(split)
    if num_goals < 1 or goal_length < 1:
        raise ValueError(f"num_goals and goal_length must be >= 1, got {num_goals}, {goal_length}")
    state = column_to_numpy(steps, "state")
    if state.shape[1] != task.state_dim:
        raise ValueError(f"the steps' states have {state.shape[1]} dims, dataset {task.name!r} {task.state_dim}")
    first, length, episode_index = view.first_row, view.length, view.index
    if len(first) and (first.min() < 0 or (first + length).max() > len(state)):
        raise ValueError("episodes table points past the end of the steps table")
    step_episode = steps.column("episode_index").to_numpy()
    bad = np.flatnonzero(step_episode[first[length > 0]] != episode_index[length > 0])
    if len(bad):
        raise ValueError(f"steps and episodes tables disagree for episodes {episode_index[bad][:5].tolist()}")

    env_seed = episodes.column("seed").to_numpy(zero_copy_only=False)
    has_seed = ~np.isnan(env_seed.astype(np.float64))
    long_enough = length >= max(goal_length, 1)
    last = state[np.clip(first + length - 1, 0, max(len(state) - 1, 0))]
    final_outcome = np.asarray(task.outcomes(last)).reshape(len(last), -1)
    if task.outcome_once_reached and (length > 0).all() and len(first):  # the most each column reached, per episode
        final_outcome = np.maximum.reduceat(np.asarray(task.outcomes(state)).reshape(len(state), -1), first, axis=0)
    solved = np.asarray(task.is_goal(final_outcome), dtype=bool).reshape(-1)
    unseeded = in_split & long_enough & solved & ~has_seed
    if unseeded.any():
        log.warning("%d solved %s episodes have no env seed and cannot be goals", unseeded.sum(), split)
    candidates = np.flatnonzero(in_split & long_enough & solved & has_seed)
    if len(candidates) == 0:
        raise ValueError(f"no {split} episode of {task.name!r} ends in a goal outcome: no goals")
    if len(candidates) < num_goals:
        log.warning("only %d %s goal candidates for %d goals requested", len(candidates), split, num_goals)
    chosen = np.random.default_rng(seed).permutation(candidates)[:num_goals]

    goal_states = state[view.last_rows(chosen, goal_length)]
    # The mode needs the whole episode: pad to a common length by repeating the last state.
    t_max = int(length[chosen].max())
    rows = first[chosen, None] + np.minimum(np.arange(t_max)[None, :], length[chosen, None] - 1)
    first_reached = task.trajectory_outcomes(state[rows])[1] if task.outcome_metrics is not None else None
    return GoalSet(
        split=split,
        episode_index=episode_index[chosen],
        episode_name=[view.name[e] for e in chosen],
        seed=env_seed[chosen].astype(np.int64),
        states=goal_states,
        outcome=final_outcome[chosen],
        mode=task.modes_of(state[rows]),
        initial_state=state[first[chosen]],
        selection_seed=seed,
        first_reached=first_reached,
    )
