"""Nodes of the `evaluate` pipeline: conditioned rollouts in the simulator, then reports."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Any

import pyarrow as pa

from cbet_pipeline.data.tables import PlayTables
from cbet_pipeline.encoders.features import FeatureMaps
from cbet_pipeline.envs.task import DatasetDescription
from cbet_pipeline.evaluation.goals import GoalSet
from cbet_pipeline.evaluation.metrics import mode_confusion
from cbet_pipeline.evaluation.plots import plot_mode_confusion, plot_trajectories
from cbet_pipeline.evaluation.run import (
    HELDOUT,
    TRAIN,
    EvaluateConfig,
    evaluate_goal_conditioned,
    evaluate_in_scenes,
    select_goal_sets,
)
from cbet_pipeline.metrics import json_metrics
from cbet_pipeline.pipelines import config_from_params, mlflow_metrics
from cbet_pipeline.policy import Policy, VisualPolicy

log = logging.getLogger(__name__)


def evaluate_config(params: dict[str, Any]) -> EvaluateConfig:
    """The stage's parameters, parsed once for its nodes."""
    return config_from_params(EvaluateConfig, params)


def select_goals(
    task: DatasetDescription, policy: Policy | VisualPolicy, tables: PlayTables, config: EvaluateConfig
) -> tuple[GoalSet, GoalSet]:
    """The held-out and training goal sets, sized for the policy's goal length."""
    sets = select_goal_sets(
        task, tables.steps, tables.episodes, config.num_goals, policy.goal_length, config.seed
    )
    return sets[HELDOUT], sets[TRAIN]


def evaluate_policy(
    task: DatasetDescription,
    policy: Policy,
    tables: PlayTables,
    heldout_goals: GoalSet,
    train_goals: GoalSet,
    video_dir: Path,
    config: EvaluateConfig,
):
    """Goal-conditioned rollouts of the state-based policy."""
    goal_sets = {HELDOUT: heldout_goals, TRAIN: train_goals}
    return _evaluate(task, policy, tables.steps, tables.episodes, goal_sets, video_dir, config)


def evaluate_visual_policy(
    task: DatasetDescription,
    policy: VisualPolicy,
    tables: PlayTables,
    features: pa.Table,
    feature_maps: FeatureMaps,
    heldout_goals: GoalSet,
    train_goals: GoalSet,
    video_dir: Path,
    config: EvaluateConfig,
):
    """The same rollouts and reports for a visual policy: both cameras rendered and encoded at
    every step, goals the encoded final frames of the goal episodes."""
    observations = policy.observation_rows_of(features, tables.steps, feature_maps)
    goal_sets = {HELDOUT: heldout_goals, TRAIN: train_goals}
    return _evaluate(task, policy, tables.steps, tables.episodes, goal_sets, video_dir, config, observations)


def _evaluate(task, policy, steps, episodes, goal_sets, video_dir, config: EvaluateConfig, observations=None):
    report = evaluate_goal_conditioned(
        policy, task, steps, episodes, config, video_dir, observations, goal_sets
    )
    m = report.metrics
    heldout = report.results[HELDOUT]
    confusion = report.confusion_markdown()
    log.info("%s evaluation by goal condition:\n%s", task.name, confusion)
    return (
        json_metrics(m),  # NaN (e.g. no mode reached) as JSON null
        mlflow_metrics(m),
        report.rollouts_frame(),
        confusion,
        plot_trajectories(heldout, report.goal_sets[HELDOUT], task),
        plot_mode_confusion(
            mode_confusion(heldout, task.num_modes),
            task.mode_names,
            title=f"{task.name}, held-out goals: conditioned vs achieved mode",
        ),
        video_dir,  # the catalog's dataset logs its videos to the run
    )


def evaluate_visual_policy_in_scenes(
    task: DatasetDescription,
    policy: VisualPolicy,
    tables: PlayTables,
    features: pa.Table,
    feature_maps: FeatureMaps,
    train_goals: GoalSet,
    video_dir: Path,
    config: EvaluateConfig,
):
    """The visual policy on evaluate_visual's training goals again, in each changed scene."""
    observations = policy.observation_rows_of(features, tables.steps, feature_maps)
    report = evaluate_in_scenes(policy, task, tables.episodes, train_goals, config, video_dir, observations)
    tables_md = report.confusion_markdown()
    log.info("%s in changed scenes, by goal condition:\n%s", task.name, tables_md)
    metrics = report.metrics
    return json_metrics(metrics), mlflow_metrics(metrics), report.rollouts_frame(), tables_md, video_dir
