"""Goal sets: end states of recorded episodes that a goal-conditioned policy is asked to reach.

A goal is the last `goal_length` states of an episode whose final outcome the dataset
description accepts as a goal (block push: both blocks in distinct targets). It keeps the
episode's env seed, so a rollout can start from the very layout the goal was recorded in,
and everything is saved to JSON so every metric can be traced back to the episodes it came
from. A dataset may ask for goals of several kinds instead (`DatasetDescription.goal_kinds`;
the fork road: a frame on one route, or the shared goal area): each kind says where in an
episode its window ends, and such a goal is scored by what its window shows.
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
from cbet_pipeline.envs.task import EPISODE_END, DatasetDescription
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
    first_reached: np.ndarray | None = (
        None  # [K, A] int64: step of the episode at which each outcome column was reached
    )
    kind: list[str] | None = None  # [K] the description's goal kind of each goal; None: all episode ends
    window_end: np.ndarray | None = (
        None  # [K] int64: the episode step of each goal's last frame; None: its last step
    )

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
        if self.kind is not None:
            self.kind = [str(x) for x in self.kind]
        if self.window_end is not None:
            self.window_end = np.asarray(self.window_end, dtype=np.int64).reshape(-1)
        sizes = {len(self.episode_name), len(self.seed), len(self.outcome), len(self.mode),
                 len(self.initial_state), *(() if self.kind is None else (len(self.kind),)),
                 *(() if self.window_end is None else (len(self.window_end),))}  # fmt: skip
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

    @property
    def kinds(self) -> list[str]:
        """[K] each goal's kind ("episode_end" for a goal set without kinds)."""
        return list(self.kind) if self.kind is not None else ["episode_end"] * len(self)

    def window_rows(self, episodes: pa.Table) -> np.ndarray:
        """[K, G]: the steps-table rows of each goal's frames (for the encoded frames of a visual policy)."""
        view = Episodes.of(episodes)
        positions = view.positions_of(self.episode_index)
        if self.window_end is None:
            return view.last_rows(positions, self.goal_length)
        return (
            view.first_row[positions, None]
            + self.window_end[:, None]
            + np.arange(1 - self.goal_length, 1)[None, :]
        )

    def last_frames(self, goal_length: int) -> GoalSet:
        """The same goals with only their last `goal_length` frames (for a policy that takes fewer)."""
        if not 1 <= goal_length <= self.goal_length:
            raise ValueError(f"goal set has {self.goal_length} frames per goal, asked for {goal_length}")
        return dataclasses.replace(self, states=self.states[:, self.goal_length - goal_length :])

    def by_outcome(self, task: DatasetDescription) -> GoalSet:
        """The same goals asked by outcome: every frame the state `task.goal_from_outcome` builds
        from the goal's outcome and its episode's first state (the kitchen: the goal's tasks done,
        the arm at its start pose), instead of the episode's recorded end."""
        states = task.goal_states_of(self.outcome, self.initial_state)
        return dataclasses.replace(
            self,
            states=_still_frames(states, self.goal_length),
            episode_name=[f"{name}:outcome" for name in self.episode_name],
            first_reached=None,  # an outcome says nothing of the order
        )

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
                    **(
                        {}
                        if self.first_reached is None
                        else {"first_reached": self.first_reached[k].tolist()}
                    ),
                    **({} if self.kind is None else {"kind": self.kind[k]}),
                    **({} if self.window_end is None else {"window_end": int(self.window_end[k])}),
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
            first_reached=(
                np.array([x["first_reached"] for x in goals], dtype=np.int64)
                if goals and all("first_reached" in x for x in goals)
                else None
            ),  # fmt: skip
            kind=[x["kind"] for x in goals] if goals and all("kind" in x for x in goals) else None,
            window_end=(
                np.array([x["window_end"] for x in goals], dtype=np.int64)
                if goals and all("window_end" in x for x in goals)
                else None
            ),  # fmt: skip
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
        raise ValueError(
            f"the steps' states have {state.shape[1]} dims, dataset {task.name!r} {task.state_dim}"
        )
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
    final_outcome = _episode_outcomes(task, state, first, length)
    solved = np.asarray(task.is_goal(final_outcome), dtype=bool).reshape(-1)
    unseeded = in_split & long_enough & solved & ~has_seed
    if unseeded.any():
        log.warning("%d solved %s episodes have no env seed and cannot be goals", unseeded.sum(), split)
    candidates = np.flatnonzero(in_split & long_enough & solved & has_seed)
    if len(candidates) == 0:
        raise ValueError(f"no {split} episode of {task.name!r} ends in a goal outcome: no goals")
    if len(candidates) < num_goals:
        log.warning("only %d %s goal candidates for %d goals requested", len(candidates), split, num_goals)
    order = np.random.default_rng(seed).permutation(candidates)
    if task.goal_kinds == (EPISODE_END,):
        chosen = order[:num_goals]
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
    return _goal_set_of_kinds(
        task, split, state, view, order, final_outcome, env_seed, num_goals, goal_length, seed
    )


def _episode_outcomes(task: DatasetDescription, state: np.ndarray, first: np.ndarray,
                      length: np.ndarray) -> np.ndarray:  # fmt: skip
    """[E, A]: what each episode achieved (its last state's outcome, or with
    `outcome_once_reached` the most each column reached)."""
    last = state[np.clip(first + length - 1, 0, max(len(state) - 1, 0))]
    final_outcome = np.asarray(task.outcomes(last)).reshape(len(last), -1)
    if task.outcome_once_reached and (length > 0).all() and len(first):
        final_outcome = np.maximum.reduceat(
            np.asarray(task.outcomes(state)).reshape(len(state), -1), first, axis=0
        )
    return final_outcome


def split_outcomes(steps: pa.Table, episodes: pa.Table, task: DatasetDescription, split: str) -> np.ndarray:
    """[E, A]: the outcomes the episodes of `split` achieved (which combinations play has done)."""
    view = Episodes.of(episodes)
    outcomes = _episode_outcomes(task, column_to_numpy(steps, "state"), view.first_row, view.length)
    return outcomes[view.in_split(split)]


def _goal_set_of_kinds(task: DatasetDescription, split: str, state: np.ndarray, view: Episodes, order: np.ndarray,
                       final_outcome: np.ndarray, env_seed: np.ndarray, num_goals: int, goal_length: int,
                       seed: int) -> GoalSet:  # fmt: skip
    """Goals of the description's kinds in turn (`share` of each per turn), from the candidate
    episodes in `order`: a kind with `window_end` takes its window there, scored by what the
    window shows. Each kind walks `order` on its own, so an episode gives at most one goal of
    each kind (a route frame and the goal area from one drive), and one without a window of
    a kind is passed over by that kind only. A kind with no episode left drops out of the turns."""
    turn = [kind for kind in task.goal_kinds for _ in range(kind.share)]
    position = {kind.name: 0 for kind in task.goal_kinds}
    chosen: list[int] = []
    ends, kinds, outcome, mode = [], [], [], []
    while len(chosen) < num_goals:
        kind = turn[len(chosen) % len(turn)]
        found = None
        while position[kind.name] < len(order) and found is None:
            e = int(order[position[kind.name]])
            position[kind.name] += 1
            episode = state[view.first_row[e] : view.first_row[e] + view.length[e]]
            end = len(episode) - 1 if kind.window_end is None else int(kind.window_end(episode))
            if end >= goal_length - 1:
                found = e, episode, end
        if found is None:  # this kind is used up: the others go on taking turns
            log.warning("no %s episode left has a %r goal", split, kind.name)
            turn = [k for k in turn if k.name != kind.name]
            if not turn:
                break
            continue
        e, episode, end = found
        if kind.window_end is None:  # the episode's end, scored by all the episode achieved
            outcome.append(final_outcome[e])
            mode.append(task.modes_of(episode[None])[0])
        else:  # what the window's frames show
            window = episode[None, end + 1 - goal_length : end + 1]
            outcome.append(task.trajectory_outcomes(window)[0][0])
            mode.append(task.modes_of(window)[0])
        chosen.append(e)
        ends.append(end)
        kinds.append(kind.name)
    if not chosen:
        raise ValueError(f"no {split} episode of {task.name!r} has a goal of any of its kinds")
    if len(chosen) < num_goals:
        log.warning("only %d %s goals for %d requested", len(chosen), split, num_goals)
    picked = np.asarray(chosen, dtype=np.int64)
    ends_arr = np.asarray(ends, dtype=np.int64)
    rows = view.first_row[picked, None] + ends_arr[:, None] + np.arange(1 - goal_length, 1)[None, :]
    first_reached = None
    if task.outcome_metrics is not None:  # over each episode up to its goal's last frame
        t_max = int(ends_arr.max()) + 1
        prefix = view.first_row[picked, None] + np.minimum(np.arange(t_max)[None, :], ends_arr[:, None])
        first_reached = task.trajectory_outcomes(state[prefix])[1]
    return GoalSet(
        split=split,
        episode_index=view.index[picked],
        episode_name=[view.name[e] for e in picked],
        seed=env_seed[picked].astype(np.int64),
        states=state[rows],
        outcome=np.asarray(outcome, dtype=np.int64).reshape(len(picked), -1),
        mode=np.asarray(mode, dtype=np.int64),
        initial_state=state[view.first_row[picked]],
        selection_seed=seed,
        first_reached=first_reached,
        kind=kinds,
        window_end=ends_arr,
    )


def _still_frames(states: np.ndarray, goal_length: int) -> np.ndarray:
    """[N, goal_length, D]: each goal state [N, D] held for every frame (an outcome has no motion)."""
    return np.repeat(states[:, None], goal_length, axis=1)


def outcome_goal(task: DatasetDescription, outcome: dict[str, int] | np.ndarray, start_state: np.ndarray,
                 goal_length: int) -> np.ndarray:  # fmt: skip
    """[goal_length, D] goal frames asking for `outcome` (by name, `{"microwave": 1, "kettle": 1}`,
    or the [A] array) from `start_state` [D]: what `Policy.act` takes as its goal."""
    values = task.outcome_of(outcome) if isinstance(outcome, dict) else np.asarray(outcome)
    return _still_frames(task.goal_states_of(values[None], np.asarray(start_state)[None]), goal_length)[0]


# A playable goal's name: the outcome's label, then the episode whose start it starts from.
PLAYABLE_NAME_SEPARATOR = "@"


def outcome_of_playable_goal(name: str) -> str:
    """The outcome label of a playable goal's name (`<outcome label>@<episode name>`)."""
    return name.split(PLAYABLE_NAME_SEPARATOR, 1)[0]


def playable_goal_set(steps: pa.Table, episodes: pa.Table, task: DatasetDescription, split: str,
                      goal_length: int, seed: int = 0) -> GoalSet:  # fmt: skip
    """One goal by outcome per `task.playable_outcomes` (the kitchen's 35 four-task combinations),
    each starting where a seeded draw of `split`'s episodes started (its env seed and first state):
    whether the policy does what it is asked, combination by combination, including those no
    episode of the split has."""
    if not task.playable_outcomes:
        raise ValueError(f"dataset {task.name!r} names no playable outcomes to ask for")
    view = Episodes.of(episodes)
    env_seed = episodes.column("seed").to_numpy(zero_copy_only=False).astype(np.float64)
    candidates = np.flatnonzero(view.in_split(split) & (view.length > 0) & ~np.isnan(env_seed))
    if len(candidates) == 0:
        raise ValueError(f"no seeded {split} episode of {task.name!r} to start goals by outcome from")
    outcome = np.asarray(task.playable_outcomes, dtype=np.int64)
    starts = np.random.default_rng(seed).permutation(candidates)
    chosen = starts[np.arange(len(outcome)) % len(starts)]
    first_state = column_to_numpy(steps, "state")[view.first_row[chosen]]
    names = [task.label_of(o) for o in outcome]
    states = task.goal_states_of(outcome, first_state)
    return GoalSet(
        split=split,
        episode_index=view.index[chosen],
        episode_name=[
            f"{name}{PLAYABLE_NAME_SEPARATOR}{view.name[e]}" for name, e in zip(names, chosen, strict=True)
        ],
        seed=env_seed[chosen].astype(np.int64),
        states=_still_frames(states, goal_length),
        outcome=outcome,
        mode=np.full(len(outcome), -1, dtype=np.int64),  # an outcome alone plays no particular mode
        initial_state=first_state,
        selection_seed=seed,
    )
