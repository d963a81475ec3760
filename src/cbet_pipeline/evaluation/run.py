"""The evaluate stage as one library call: both goal sets, the goal-removed reference run,
metrics, tables and figures. Kedro's node only unpacks parameters and saves the outputs."""

from __future__ import annotations

import contextlib
import json
import logging
import shutil
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow as pa
import torch

from cbet_pipeline.data.episodes import Episodes
from cbet_pipeline.data.tables import TRAIN as TRAIN_SPLIT
from cbet_pipeline.data.tables import VALIDATION
from cbet_pipeline.data.windows import RowSource, take_rows
from cbet_pipeline.envs.pool import EnvPool
from cbet_pipeline.envs.task import DatasetDescription
from cbet_pipeline.evaluation.goals import (
    GoalSet,
    build_goal_set,
    outcome_of_playable_goal,
    playable_goal_set,
    split_outcomes,
)
from cbet_pipeline.evaluation.metrics import (
    condition_confusion,
    condition_names,
    condition_outcomes,
    confusion_frame,
    kind_metrics,
    mode_confusion,
    outcome_table,
    outcome_table_metrics,
    summarize,
)
from cbet_pipeline.evaluation.rollout import RolloutPolicy, RolloutResult, run_rollouts, write_outcome_videos
from cbet_pipeline.metrics import markdown_rows
from cbet_pipeline.policy import VisualPolicy
from cbet_pipeline.processes import die_with_parent, spawn_context
from cbet_pipeline.seeding import derived_seed

log = logging.getLogger(__name__)

HELDOUT, TRAIN, UNCONDITIONAL, SCRIPTED = "heldout", "train", "unconditional", "scripted"
# goals by outcome: the held-out goals asked by their outcome alone, and every playable outcome
OUTCOME, PLAYABLE, PLAYABLE_UNCONDITIONAL = "outcome", "playable", "playable_unconditional"
GOAL_SET_SPLITS = {HELDOUT: VALIDATION, TRAIN: TRAIN_SPLIT}  # goal set -> the split its episodes come from
# a run of rollouts: (name, goal set name, conditioned, rollouts per goal, the simulator's env options)
Run = tuple[str, str, bool, int, dict[str, Any]]


@dataclass(frozen=True)
class EvaluateConfig:
    num_goals: int = 50
    rollouts_per_goal: int = 2
    max_steps: int = 300
    workers: int = 2
    videos: int = 4  # rollouts filmed per goal set (overhead camera, goal drawn in)
    camera_size: int = 96
    seed: int = 0
    train_reference: bool = True  # also roll out on training goals (how well the fit holds; costs a run)
    unconditional_reference: bool = True  # also run the same model with the goal removed
    unconditional_rollouts_per_goal: int | None = (
        None  # the goal-removed reference's (None: rollouts_per_goal)
    )
    scripted_reference: bool = (
        True  # and the scripted agent on the held-out goals (where the simulator has one)
    )
    # End a rollout once its goal is fully done (datasets whose outcomes stay reached, the
    # kitchen's): the same scores, fewer frames rendered.
    stop_at_goal: bool = False
    # A visual policy's conditioned runs also film one success and one failure per goal kind
    # (`<run>/outcomes/` in the videos), from the frames it saw: chosen once outcomes are known.
    outcome_videos: bool = False
    num_threads: int = 2  # torch threads of the policy (in this process): fixed, so runs repeat bit for bit
    # Scenes changed at evaluation only, by name: the simulator's env options for each (the
    # kitchen's {"distractors": 2}); `evaluate_in_scenes` rolls a goal set out in each, as
    # `<name>_...` metrics (the evaluate stages themselves leave them alone).
    scene_variants: dict[str, dict[str, Any]] = field(default_factory=dict)
    # Goals by outcome (datasets with `goal_from_outcome`): the held-out goals again, asked by
    # their outcome alone (`outcome_...` metrics), and one goal per playable outcome, with and
    # without the goal (`playable_...`, `playable_unconditional_...`, a per-outcome table).
    outcome_goals: bool = False
    playable_rollouts_per_goal: int | None = None  # per playable outcome (None: rollouts_per_goal)

    def __post_init__(self) -> None:
        reserved = {HELDOUT, TRAIN, UNCONDITIONAL, SCRIPTED, OUTCOME, PLAYABLE, PLAYABLE_UNCONDITIONAL}
        bad = [n for n in self.scene_variants if n in reserved or not str(n).isidentifier()]
        if bad:
            raise ValueError(
                f"scene variant names must be identifiers other than {sorted(reserved)}, got {bad}"
            )


@dataclass
class EvaluationReport:
    task: DatasetDescription
    metrics: dict[str, float]
    goal_sets: dict[str, GoalSet]
    results: dict[str, RolloutResult] = field(default_factory=dict)
    run_goal_sets: dict[str, str] = field(
        default_factory=dict
    )  # run -> its goal set (default: HELDOUT or the run's name)
    outcome_tables: dict[str, Any] = field(default_factory=dict)  # goal set -> per-outcome DataFrame

    def goal_set_of(self, run: str) -> GoalSet:
        name = self.run_goal_sets.get(run, HELDOUT if run == UNCONDITIONAL else run)
        return self.goal_sets[name]

    def rollouts_frame(self):
        import pandas as pd

        frames = []
        for name, result in self.results.items():
            df = result.to_frame()
            df.insert(0, "run", name)
            gs = self.goal_set_of(name)
            df.insert(1, "goal_episode", [gs.episode_name[i] for i in result.goal_index])
            frames.append(df)
        return pd.concat(frames, ignore_index=True)

    def confusion_markdown(self) -> str:
        parts = [f"## {name}: goals by outcome, one per row (mean score of its rollouts)\n\n{markdown_table(table)}\n"
                 for name, table in self.outcome_tables.items()]  # fmt: skip
        if not self.task.num_modes:
            if all(self.goal_set_of(n).kind is None for n in self.results):
                return "\n".join([*parts, f"{self.task.name} has no play modes: no mode confusion.\n"])
            for name, result in self.results.items():  # no modes, but goals of kinds: what each kind got done
                goal_set = self.goal_set_of(name)
                table = condition_outcomes(result, goal_set.kinds)
                parts.append(f"## {name}: goal kind (rows) vs the goal's outcomes completed (columns, rollouts)\n\n"
                             f"{markdown_table(table)}\n")  # fmt: skip
                if self.task.kind_tables is not None:
                    parts.append(f"### {name}, as the benchmark reports it\n\n{self.task.kind_tables(table)}")
            return "\n".join(parts)
        for name, result in self.results.items():
            goal_set = self.goal_set_of(name)
            if goal_set.kind is not None:  # goals of several kinds: one row per condition
                conditions = condition_names(goal_set.kinds, goal_set.mode, self.task.mode_names)
                table = condition_confusion(result, conditions, self.task.mode_names)
                parts.append(f"## {name}: goal condition (rows) vs {self.task.name} mode achieved (columns)\n\n"
                             f"{markdown_table(table)}\n")  # fmt: skip
                continue
            table = confusion_frame(mode_confusion(result, self.task.num_modes), self.task.mode_names)
            parts.append(
                f"## {name}: conditioned mode (rows) vs achieved mode (columns)\n\n{markdown_table(table)}\n"
            )
        return "\n".join(parts)


def select_goal_sets(task: DatasetDescription, steps: pa.Table, episodes: pa.Table, num_goals: int, goal_length: int,
                     seed: int) -> dict[str, GoalSet]:  # fmt: skip
    """The held-out (validation) and training goal sets `evaluate_goal_conditioned` rolls out on
    (and the comparison saves for every method), `num_goals` of `goal_length` frames each."""
    return {
        name: build_goal_set(steps, episodes, task, split, num_goals, goal_length, seed)
        for name, split in GOAL_SET_SPLITS.items()
    }


def evaluate_goal_conditioned(
    policy: RolloutPolicy,
    task: DatasetDescription,
    steps: pa.Table,
    episodes: pa.Table,
    config: EvaluateConfig,
    video_dir: str | Path | None = None,
    observations: np.ndarray | RowSource | None = None,
    goal_sets: dict[str, GoalSet] | None = None,
) -> EvaluationReport:
    """Roll the policy out on held-out (validation) and training goals, and once more on the
    held-out goals with the goal removed, as a reference for what conditioning adds (the last
    two as `config` asks).

    `goal_sets` {"heldout": ..., "train": ...} replaces the goal sets built from the tables.
    `observations` [steps rows, D]: what the policy observes for each recorded step when it
    is not the state (a visual policy's encoded frames); goals are then those rows."""
    sizes = policy.frame_sizes if isinstance(policy, VisualPolicy) else set()
    if sizes and sizes != {config.camera_size}:  # a policy reading no camera renders none
        raise ValueError(f"evaluate camera_size {config.camera_size} differs from the encoders' frames "
                         f"{sorted(sizes)}")  # fmt: skip
    if video_dir is not None and Path(video_dir).exists():
        shutil.rmtree(video_dir)  # videos of an earlier run would mislead
    torch.set_num_threads(config.num_threads)
    if goal_sets is None:  # saved goal sets (the evaluate stage's, a comparison's) are used as they are
        goal_sets = select_goal_sets(task, steps, episodes, config.num_goals, policy.goal_length, config.seed)
    # (name, goal set, conditioned, rollouts per goal, env options)
    runs: list[Run] = [(HELDOUT, HELDOUT, True, config.rollouts_per_goal, {})]
    if config.train_reference:
        runs.append((TRAIN, TRAIN, True, config.rollouts_per_goal, {}))
    per_goal = config.unconditional_rollouts_per_goal
    per_goal = config.rollouts_per_goal if per_goal is None else per_goal
    if config.unconditional_reference:
        runs.append((UNCONDITIONAL, HELDOUT, False, per_goal, {}))
    if config.outcome_goals:
        goal_sets = {**goal_sets, **outcome_goal_sets(task, steps, episodes, goal_sets[HELDOUT], policy.goal_length,
                                                      config.seed, observations)}  # fmt: skip
        runs.append((OUTCOME, OUTCOME, True, config.rollouts_per_goal, {}))
        if PLAYABLE in goal_sets:
            playable = config.playable_rollouts_per_goal or config.rollouts_per_goal
            runs.append((PLAYABLE, PLAYABLE, True, playable, {}))
            if config.unconditional_reference:
                runs.append((PLAYABLE_UNCONDITIONAL, PLAYABLE, False, playable, {}))
    results, metrics = _roll_out(policy, task, episodes, goal_sets, runs, config, video_dir, observations)
    tables = {}
    if PLAYABLE in results:
        names = [outcome_of_playable_goal(name) for name in goal_sets[PLAYABLE].episode_name]
        seen = split_outcomes(steps, episodes, task, TRAIN_SPLIT)
        tables[PLAYABLE] = outcome_table(names, results[PLAYABLE], results.get(PLAYABLE_UNCONDITIONAL), seen)
        metrics.update(outcome_table_metrics(tables[PLAYABLE], PLAYABLE))
    if config.scripted_reference and task.require_simulator().scripted_play is not None:
        scripted = scripted_reference(task, goal_sets[HELDOUT], episodes, config)
        metrics.update(
            summarize(scripted, task.num_modes, prefix=SCRIPTED, outcome_metrics=task.outcome_metrics)
        )
        if goal_sets[HELDOUT].kind is not None:
            metrics.update(kind_metrics(scripted, goal_sets[HELDOUT].kinds, prefix=SCRIPTED))
    log.info(
        "%s: heldout_goal_score=%.3f train_goal_score=%.3f unconditional(goal removed)=%.3f env_steps/s=%.0f",
        task.name,
        metrics["heldout_goal_score"],
        metrics.get("train_goal_score", float("nan")),
        metrics.get("unconditional_goal_score", float("nan")),
        metrics["env_steps_per_s"],
    )
    return EvaluationReport(
        task, metrics, goal_sets, results, {name: goal for name, goal, *_ in runs}, tables
    )


def outcome_goal_sets(task: DatasetDescription, steps: pa.Table, episodes: pa.Table, heldout: GoalSet,
                      goal_length: int, seed: int, observations: Any = None) -> dict[str, GoalSet]:  # fmt: skip
    """The goal sets by outcome: the held-out goals asked by their outcome alone, and (where the
    dataset names them) one goal per playable outcome from the held-out episodes' starts."""
    if task.goal_from_outcome is None:
        raise ValueError(f"outcome_goals: dataset {task.name!r} cannot build goals from outcomes")
    if observations is not None:
        raise ValueError(
            "outcome_goals: goals by outcome are states, and this policy observes encoded frames"
        )
    sets = {OUTCOME: heldout.by_outcome(task)}
    if task.playable_outcomes:
        sets[PLAYABLE] = playable_goal_set(steps, episodes, task, VALIDATION, goal_length, seed)
    return sets


def evaluate_in_scenes(
    policy: RolloutPolicy,
    task: DatasetDescription,
    episodes: pa.Table,
    goal_set: GoalSet,
    config: EvaluateConfig,
    video_dir: str | Path | None = None,
    observations: np.ndarray | RowSource | None = None,
) -> EvaluationReport:
    """Roll the policy out on `goal_set` once in each of `config.scene_variants` (the paper's
    distractors: the kitchen's `{"distractors": 2}`), `<variant>_...` metrics each: how much
    of what it does in the recorded scene survives a changed one."""
    if not config.scene_variants:
        raise ValueError("evaluate_in_scenes needs scene_variants (name -> the simulator's env options)")
    simulator = task.require_simulator()
    for options in config.scene_variants.values():
        simulator.check_env_options(options)
    if video_dir is not None and Path(video_dir).exists():
        shutil.rmtree(video_dir)
    torch.set_num_threads(config.num_threads)
    runs: list[Run] = [(name, TRAIN, True, config.rollouts_per_goal, dict(options))
                       for name, options in config.scene_variants.items()]  # fmt: skip
    goal_sets = {TRAIN: goal_set}
    results, metrics = _roll_out(policy, task, episodes, goal_sets, runs, config, video_dir, observations)
    log.info("%s in changed scenes: %s", task.name,
             ", ".join(f"{name}_goal_score={metrics[f'{name}_goal_score']:.3f}" for name, *_ in runs))  # fmt: skip
    return EvaluationReport(task, metrics, goal_sets, results, {name: goal for name, goal, *_ in runs})


def _roll_out(policy: RolloutPolicy, task: DatasetDescription, episodes: pa.Table, goal_sets: dict[str, GoalSet],
              runs: list[Run], config: EvaluateConfig, video_dir: str | Path | None,
              observations: np.ndarray | RowSource | None) -> tuple[dict[str, RolloutResult], dict[str, float]]:  # fmt: skip
    """Every run in one pool of the simulator's workers (one start-up for all): results and metrics."""
    results: dict[str, RolloutResult] = {}
    metrics: dict[str, float] = {}
    rollouts = max(len(goal_sets[goal_name]) * per_goal for _, goal_name, _, per_goal, _ in runs)
    with contextlib.ExitStack() as own:
        pool = own.enter_context(EnvPool(task.require_simulator(), max(1, min(config.workers, rollouts))))
        # a visual run's frames until its outcome videos are written (GBs: not in the catalog)
        frames_dir = None
        if config.outcome_videos and video_dir and policy.cameras:
            frames_dir = Path(own.enter_context(tempfile.TemporaryDirectory(prefix="cbet-frames-")))
        for name, goal_name, conditioned, rollouts_per_goal, options in runs:
            videos = Path(video_dir) / name if video_dir and config.videos else None
            log.info(
                "evaluate %s: %d goals x %d rollouts%s%s",
                name,
                len(goal_sets[goal_name]),
                rollouts_per_goal,
                "" if conditioned else " (goal removed)",
                f" in a scene with {options}" if options else "",
            )
            goal_obs = (
                None if observations is None else goal_rows_of(goal_sets[goal_name], episodes, observations)
            )
            labels = None
            if policy.conditioning == "label":
                labels = goal_labels_of(goal_sets[goal_name], episodes, policy.label_dim)
            store = frames_dir / f"{name}.npy" if frames_dir is not None and conditioned else None
            results[name] = run_rollouts(
                policy,
                goal_sets[goal_name],
                task,
                rollouts_per_goal=rollouts_per_goal,
                max_steps=config.max_steps,
                workers=config.workers,
                conditioned=conditioned,
                record_video_for=config.videos if videos else 0,
                camera_size=config.camera_size,
                seed=config.seed,
                video_dir=videos,
                goal_observations=goal_obs,
                goal_labels=labels,
                pool=pool,
                env_options=options,
                stop_at_goal=config.stop_at_goal,
                frame_store=store,
            )
            if store is not None:
                write_outcome_videos(results[name], task, goal_sets[goal_name].kind, store,
                                     Path(video_dir) / name / "outcomes")  # fmt: skip
                store.unlink()
            metrics.update(
                summarize(results[name], task.num_modes, prefix=name, outcome_metrics=task.outcome_metrics)
            )
            if goal_sets[goal_name].kind is not None:
                metrics.update(kind_metrics(results[name], goal_sets[goal_name].kinds, prefix=name))
    total_steps = sum(r.total_env_steps for r in results.values())
    total_wall = sum(r.wall_s for r in results.values())
    metrics["env_steps_per_s"] = total_steps / total_wall if total_wall > 0 else float("nan")
    return results, metrics


def scripted_reference(task: DatasetDescription, goal_set: GoalSet, episodes: pa.Table,
                       config: EvaluateConfig) -> RolloutResult:  # fmt: skip
    """The simulator's scripted agent playing each goal episode's plan again, `rollouts_per_goal`
    times, scored like the policy: the ceiling the policy's score is read against."""
    play = task.require_simulator().scripted_play
    assert play is not None
    view = Episodes.of(episodes)
    positions = view.positions_of(goal_set.episode_index)
    metadata = episodes.column("metadata_json").to_pylist()
    goal_index = np.repeat(np.arange(len(goal_set)), config.rollouts_per_goal)
    seeds = [derived_seed(config.seed, 11, g, r, bits=31)
             for g, r in zip(goal_index, np.tile(np.arange(config.rollouts_per_goal), len(goal_set)))]  # fmt: skip
    jobs = [json.loads(metadata[positions[g]]) for g in goal_index]
    start = time.perf_counter()
    with ProcessPoolExecutor(config.workers, mp_context=spawn_context(), initializer=die_with_parent) as pool:
        played = list(pool.map(play, jobs, seeds, [config.max_steps] * len(jobs)))
    wall = time.perf_counter() - start
    steps = np.array([len(p) - 1 for p in played])
    t_max = max(len(p) for p in played)
    trajectory = np.stack([np.concatenate([p, np.repeat(p[-1:], t_max - len(p), axis=0)]) for p in played])
    outcome, first_reached = task.trajectory_outcomes(trajectory)
    goal_outcome = goal_set.outcome[goal_index]
    return RolloutResult(
        goal_index=goal_index, goal_mode=goal_set.mode[goal_index], goal_outcome=goal_outcome, outcome=outcome,
        score=task.goal_scores(outcome, goal_outcome), steps=steps, achieved_mode=task.modes_of(trajectory),
        wall_s=wall, outcome_names=task.outcome_names, max_score=task.max_score, split=goal_set.split,
        first_reached=first_reached,
        goal_first_reached=None if goal_set.first_reached is None else goal_set.first_reached[goal_index],
    )  # fmt: skip


def goal_rows_of(goal_set: GoalSet, episodes: pa.Table, observations: np.ndarray | RowSource) -> np.ndarray:
    """[goals, G, D]: the rows of `observations` for each goal's last G recorded steps."""
    rows = np.asarray(goal_set.window_rows(episodes))
    return take_rows(observations, rows.reshape(-1)).reshape(*rows.shape, -1)


def goal_labels_of(goal_set: GoalSet, episodes: pa.Table, label_dim: int) -> np.ndarray:
    """[goals, L]: each goal episode's label (`Episodes.labels`), what a label-conditioned policy reads."""
    view = Episodes.of(episodes)
    return view.labels(label_dim, view.positions_of(goal_set.episode_index))


def markdown_table(df) -> str:
    """A DataFrame as a GitHub Markdown table (index included), without extra dependencies."""
    header = [str(df.index.name or "")] + [str(c) for c in df.columns]
    return markdown_rows(
        header, ([str(i)] + [_fmt(v) for v in row] for i, row in zip(df.index, df.itertuples(index=False)))
    )


def _fmt(value) -> str:
    return f"{value:.3f}" if isinstance(value, float) else str(value)
