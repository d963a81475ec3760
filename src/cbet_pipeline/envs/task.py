"""What every stage needs to know about a dataset, written once per simulator.

A `DatasetDescription` names a dataset's state and action dimensions, which of them the
policy and its goals keep, its cameras and play modes, and the functions that say what a
state sequence achieved and how well it matches a goal. `Simulator` is the part only a
dataset recorded in simulation has: an environment to roll policies out in, a goal-drawing
video recorder and a scripted play collector. Generic code (evaluation, encoders, the
pipelines) reaches a simulator only through these two types, never by importing it.

Outcomes are small integer arrays per state (block push: the target each block sits in,
or -1). Everything here is vectorised over leading dimensions.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np

if TYPE_CHECKING:
    import pandas as pd


class SimulatorEnv(Protocol):
    """What the rollout pool uses of an environment (Gymnasium API plus camera frames)."""

    def reset(self, *, seed: int | None = None) -> tuple[np.ndarray, dict]: ...

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict]: ...

    def render_camera(self, camera: str) -> np.ndarray: ...

    def close(self) -> None: ...


class GoalVideo(Protocol):
    """One rollout's video: a frame per `capture(env)`, with the goal drawn in."""

    def capture(self, env: Any) -> None: ...

    def close(self) -> Path: ...


class CollectResult(Protocol):
    """What a play collector reports: flat float metrics and one line for the log."""

    def metrics(self) -> dict[str, float]: ...

    def describe(self) -> str: ...


@dataclass(frozen=True)
class Simulator:
    """A dataset's simulator: environments, goal videos and scripted play collection.

    `make_env(camera_size, cameras, max_steps, **options)` builds one environment (picklable
    arguments only: rollout workers build their own); `env_options` names the keyword options
    it takes, scene changes an evaluation may ask for (the kitchen's `distractors`). `goal_video(env, path, goal_state,
    size, fps)` films a rollout with the goal drawn in. `collect(out_dir, params)` records
    the scripted play dataset from the `collect` parameters. `scripted_play(metadata, seed,
    max_steps) -> states [T, D]`, where a simulator has it, plays a recorded episode's plan
    again with the scripted agent (a picklable module-level function): the agent's own score
    on the evaluation's goals, the ceiling a policy is measured against.
    """

    env_id: str
    control_hz: float
    make_env: Callable[..., SimulatorEnv]
    goal_video: Callable[[Any, str | Path, np.ndarray | None, int, float], GoalVideo]
    collect: Callable[[Path, dict[str, Any]], CollectResult]
    scripted_play: Callable[[dict[str, Any], int, int], np.ndarray] | None = None
    env_options: tuple[str, ...] = ()

    def check_env_options(self, options: dict[str, Any]) -> None:
        unknown = sorted(set(options) - set(self.env_options))
        if unknown:
            raise ValueError(f"{self.env_id} takes the env options {list(self.env_options)}, not {unknown}")


@dataclass(frozen=True)
class GoalKind:
    """One kind of evaluation goal a dataset asks for (fork road: a frame on a route, or the goal area).

    `window_end(states [T, D]) -> step`: where in a recorded episode this kind's goal window ends
    (-1: the episode has none); such a goal's outcome and mode are its window's own, what its
    frames show. Kinds take turns in a goal set, `share` goals each per turn."""

    name: str
    share: int = 1
    window_end: Callable[[np.ndarray], int] | None = (
        None  # None: the episode's last frames, scored by the episode's outcome
    )

    def __post_init__(self) -> None:
        if self.share < 1 or not self.name.isidentifier():
            raise ValueError(f"goal kind {self.name!r}: share must be >= 1 and the name an identifier")


EPISODE_END = GoalKind("episode_end")


@dataclass(frozen=True)
class EvaluationProtocol:
    """The dataset's default goal-conditioned evaluation (the evaluate parameters override it)."""

    num_goals: int = 50
    rollouts_per_goal: int = 2
    max_steps: int = 300


# `{method: {goal kind: [each seed's mean score]}}`, each kind's rollouts per seed -> markdown
MethodKindTables = Callable[[dict[str, dict[str, list[float]]], dict[str, int]], str]


@dataclass(frozen=True)
class DatasetDescription:
    """A dataset/task: names, dimensions, and the rules that score what a policy did.

    `outcomes(states[..., D]) -> [..., len(outcome_names)]` int: what each state has
    achieved. `goal_scores(outcomes[N, A], goal_outcomes[N, A]) -> [N]` in 0..max_score.
    `is_goal(outcomes[N, A]) -> [N]` bool: an episode ending there can serve as a goal.
    `achieved_modes(states[N, T, D]) -> [N]`: the play mode a state sequence carried out,
    or -1; None for a dataset without play modes. `probe_dims` are the state dimensions an
    image representation must recover (block push: the blocks' xy), read out by the encoder
    diagnostic, in points of `probe_point_size` coordinates.
    `draw_rollout(ax, trace[T, len(probe_dims)], start_state, goal_state)` draws one rollout
    panel; `plot_play(steps, episodes)` a figure of the recorded play.
    With `outcome_once_reached` a trajectory's outcome is the largest each column reached at
    any step (kitchen: a task completed stays completed, as the env counts it), not its final
    state's. `outcome_metrics(outcome, goal_outcome, first_reached, goal_first_reached)`
    returns the dataset's own rollout numbers (kitchen: per-task rates, extra tasks, order).
    """

    name: str
    state_names: tuple[str, ...]
    action_names: tuple[str, ...]
    outcome_names: tuple[str, ...]
    max_score: float
    outcomes: Callable[[np.ndarray], np.ndarray]
    goal_scores: Callable[[np.ndarray, np.ndarray], np.ndarray]
    is_goal: Callable[[np.ndarray], np.ndarray]
    cameras: tuple[str, ...] = ()
    proprio_dims: tuple[int, ...] = ()
    proprio_encoding: str = (
        "angle"  # how a visual observation reads proprio_dims: "angle" (sin, cos) or "linear"
    )
    policy_state_dims: tuple[int, ...] | None = None  # None: the policy sees every state dimension
    goal_dims: tuple[int, ...] | None = None  # None: goals keep every state dimension
    # The compact achieved goal that goal-reaching rewards compare (WGCSL, GoFAR): its state
    # dims (None: goal_dims) and the distance within which a goal counts as reached, in their
    # units (None: the dataset defines no such reward).
    achieved_goal_dims: tuple[int, ...] | None = None
    goal_reached_distance: float | None = None
    mode_names: tuple[str, ...] = ()
    achieved_modes: Callable[[np.ndarray], np.ndarray] | None = None
    goal_rule: str = "episode_end"
    probe_dims: tuple[int, ...] = ()
    probe_point_size: int = 2  # probe_dims come in points of this many coordinates (block push: xy)
    evaluation: EvaluationProtocol = EvaluationProtocol()
    outcome_once_reached: bool = False
    outcome_metrics: Callable[..., dict[str, float]] | None = None
    draw_rollout: Callable[..., None] | None = None
    plot_play: Callable[..., Any] | None = None
    simulator: Simulator | None = None
    # `import_episode(format, episode) -> episode`: an episode read from another format
    # (`data.foreign`: "bet", "minari", "lerobot") in this dataset's state layout, with the
    # extras our recordings carry; None: imported states must already have this layout.
    import_episode: Callable[[str, dict[str, Any]], dict[str, Any]] | None = None
    # The kinds of evaluation goal, in turn; the default, the last frames of episodes that ended in a goal.
    goal_kinds: tuple[GoalKind, ...] = (EPISODE_END,)
    # The goal kinds' outcomes table (`evaluation.metrics.outcomes_by_kind`) -> markdown in the
    # form the dataset's benchmark reports it (the visual kitchen: the paper's Tables 4 and 5).
    kind_tables: Callable[[pd.DataFrame], str] | None = None
    # The same for a comparison of methods: `{method: {kind: [each seed's mean score]}}` and each
    # kind's rollouts per seed -> markdown, a row per method (the paper's rows beside).
    method_kind_tables: MethodKindTables | None = None
    # Goals by outcome: `goal_from_outcome(outcome [N, A], start [N, D]) -> [N, D]`, a state whose
    # outcome is `outcome` and whose other dims are `start`'s (the kitchen: the asked tasks'
    # objects at their goals, the arm at its start pose), so that a user can say what should be
    # done rather than record it; only its `achieved_goal` dims mean anything, and a policy
    # trained with `goal_keep: outcome` reads no others. `playable_outcomes` are the outcomes
    # the scripted play can reach (the kitchen's 35 four-task combinations), evaluated one by one.
    goal_from_outcome: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = None
    playable_outcomes: tuple[tuple[int, ...], ...] = ()
    # `outcome_label(outcome [A]) -> str` names an outcome in tables (the kitchen: its tasks
    # joined by "+"); None: "name=value" per column.
    outcome_label: Callable[[np.ndarray], str] | None = None

    def __post_init__(self) -> None:
        if not self.name.isidentifier():
            raise ValueError(
                f"dataset name {self.name!r} must be an identifier (it names folders and namespaces)"
            )
        for field_name in (
            "policy_state_dims",
            "goal_dims",
            "achieved_goal_dims",
            "proprio_dims",
            "probe_dims",
        ):
            dims = getattr(self, field_name)
            if dims is not None and any(not 0 <= d < self.state_dim for d in dims):
                raise ValueError(
                    f"{self.name}: {field_name} {dims} lie outside the {self.state_dim} state dims"
                )
        if self.probe_point_size < 1 or len(self.probe_dims) % self.probe_point_size:
            raise ValueError(
                f"{self.name}: probe_dims {self.probe_dims} are not points of {self.probe_point_size}"
            )
        if not self.goal_kinds or len({k.name for k in self.goal_kinds}) != len(self.goal_kinds):
            raise ValueError(f"{self.name}: goal_kinds must be distinct and at least one")
        if self.max_score <= 0:
            raise ValueError(f"{self.name}: max_score must be > 0, got {self.max_score}")
        if any(len(o) != len(self.outcome_names) for o in self.playable_outcomes):
            raise ValueError(f"{self.name}: playable_outcomes must have one value per outcome "
                             f"{list(self.outcome_names)}")  # fmt: skip
        if self.playable_outcomes and self.goal_from_outcome is None:
            raise ValueError(f"{self.name}: playable_outcomes need goal_from_outcome to build their goals")
        if self.goal_reached_distance is not None and not self.goal_reached_distance > 0:
            raise ValueError(
                f"{self.name}: goal_reached_distance must be > 0, got {self.goal_reached_distance}"
            )

    @property
    def achieved_goal(self) -> tuple[int, ...]:
        """The state dims of the compact achieved goal."""
        dims = self.achieved_goal_dims if self.achieved_goal_dims is not None else self.goal_dims
        return tuple(range(self.state_dim)) if dims is None else tuple(dims)

    def outcome_of(self, values: dict[str, int]) -> np.ndarray:
        """[A] int: an outcome from its columns by name (`outcome_names`); columns left out are 0
        (the kitchen: a task not asked for is not done). Unknown names are refused."""
        unknown = sorted(set(values) - set(self.outcome_names))
        if unknown:
            raise ValueError(f"{self.name} has the outcomes {list(self.outcome_names)}, not {unknown}")
        return np.array([int(values.get(name, 0)) for name in self.outcome_names], dtype=np.int64)

    def label_of(self, outcome: np.ndarray) -> str:
        """An outcome's name for tables and goal names."""
        if self.outcome_label is not None:
            return self.outcome_label(np.asarray(outcome))
        return ",".join(f"{n}={int(v)}" for n, v in zip(self.outcome_names, outcome, strict=True))

    def goal_states_of(self, outcome: np.ndarray, start: np.ndarray) -> np.ndarray:
        """[N, D] goal states for outcomes [N, A] from start states [N, D] (`goal_from_outcome`),
        checked to reach the outcome they were built for."""
        if self.goal_from_outcome is None:
            raise ValueError(
                f"dataset {self.name!r} cannot build a goal from an outcome (no goal_from_outcome)"
            )
        outcome = np.asarray(outcome, dtype=np.int64).reshape(-1, len(self.outcome_names))
        start = np.asarray(start, dtype=np.float32).reshape(len(outcome), self.state_dim)
        states = np.asarray(self.goal_from_outcome(outcome, start), dtype=np.float32)
        reached = np.asarray(self.outcomes(states)).reshape(outcome.shape)
        if (wrong := np.flatnonzero((reached != outcome).any(axis=1))).size:
            raise ValueError(f"{self.name}: the goal built for outcome {outcome[wrong[0]].tolist()} "
                             f"reaches {reached[wrong[0]].tolist()}")  # fmt: skip
        return states

    @property
    def state_dim(self) -> int:
        return len(self.state_names)

    @property
    def action_dim(self) -> int:
        return len(self.action_names)

    @property
    def num_modes(self) -> int:
        return len(self.mode_names)

    @property
    def has_simulator(self) -> bool:
        return self.simulator is not None

    def require_simulator(self) -> Simulator:
        if self.simulator is None:
            raise ValueError(f"dataset {self.name!r} has no simulator: its rollout stages cannot run")
        return self.simulator

    def check_recorded(self, state_dim: int, action_dim: int, where: str) -> None:
        """Refuse recordings whose sizes are not this dataset's (say, another simulator's)."""
        if (state_dim, action_dim) != (self.state_dim, self.action_dim):
            raise ValueError(
                f"{where}: recorded states have {state_dim} dims and actions {action_dim}, but dataset "
                f"{self.name!r} has {self.state_dim} ({', '.join(self.state_names)}) and {self.action_dim}"
            )

    def trajectory_outcomes(self, states: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(outcome [N, A], first_reached [N, A]) of state sequences [N, T, D]: what each achieved
        (its final state's outcome, or with `outcome_once_reached` the most each column reached)
        and the first step at which each column held that value. Sequences padded by repeating
        their last state give the same answer."""
        states = np.asarray(states)
        if states.ndim != 3 or states.shape[-1] != self.state_dim or states.shape[1] == 0:
            raise ValueError(f"states must be [N, T>0, {self.state_dim}], got {states.shape}")
        per_step = np.asarray(self.outcomes(states)).reshape(states.shape[0], states.shape[1], -1)
        outcome = per_step.max(axis=1) if self.outcome_once_reached else per_step[:, -1]
        first_reached = (per_step == outcome[:, None, :]).argmax(axis=1)
        return outcome, first_reached

    def modes_of(self, states: np.ndarray) -> np.ndarray:
        """[N] play mode of each state sequence [N, T, D], all -1 for a dataset without modes."""
        states = np.asarray(states)
        if states.ndim != 3 or states.shape[-1] != self.state_dim or states.shape[1] == 0:
            raise ValueError(f"states must be [N, T>0, {self.state_dim}], got {states.shape}")
        if self.achieved_modes is None:
            return np.full(len(states), -1, dtype=np.int64)
        return np.asarray(self.achieved_modes(states), dtype=np.int64)
