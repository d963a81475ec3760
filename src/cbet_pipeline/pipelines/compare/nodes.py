"""Nodes of the `compare` pipeline: parameters in, `comparison` calls (which hold the MLflow
parent and child runs), tables out."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pyarrow as pa

from cbet_pipeline.comparison import MethodSpec, kind_trials, run_method, summarize
from cbet_pipeline.data.tables import PlayTables
from cbet_pipeline.encoders.features import VisualEncoder, observation_rows
from cbet_pipeline.envs.task import DatasetDescription
from cbet_pipeline.evaluation.goals import GoalSet
from cbet_pipeline.evaluation.run import EvaluateConfig, select_goal_sets
from cbet_pipeline.fitting import TrainingRecipe
from cbet_pipeline.metrics import json_metrics
from cbet_pipeline.models.bins import ActionBins
from cbet_pipeline.pipelines import config_from_params, mlflow_metrics
from cbet_pipeline.pipelines.train.config import TrainStageConfig, VisualTrainStageConfig


def build_comparison_goals(task: DatasetDescription, tables: PlayTables, params: dict[str, Any]) -> dict:
    """The goal sets every method is evaluated on, saved once (G frames; shorter-goal methods use the last ones)."""
    c = params["common"]
    sets = select_goal_sets(
        task, tables.steps, tables.episodes, c["num_goals"], c["goal_length"], c["goal_seed"]
    )
    return {k: g.to_dict() for k, g in sets.items()}


def _run_method(method: str, task: DatasetDescription, tables: PlayTables, bins: ActionBins, goal_sets: dict,
                run_dir: Path, recipe: TrainingRecipe, params: dict[str, Any], observations=None,
                encoder: VisualEncoder | None = None) -> dict:  # fmt: skip
    """Every seed of `method`, logged as child runs of the comparison's parent run."""
    common = params["common"]
    if method not in params["methods"]:
        raise KeyError(
            f"the comparison parameters have no method {method!r} (they have {sorted(params['methods'])})"
        )
    spec = MethodSpec.from_params(method, params["methods"][method], recipe, common).for_dataset(task)
    sets = {k: GoalSet.from_dict(v) for k, v in goal_sets.items()}
    evaluate = config_from_params(EvaluateConfig, common["evaluate"])
    return run_method(task, spec, tables.steps, tables.episodes, bins.centers, sets, evaluate, run_dir, common,
                      list(params["methods"]), observations, encoder)  # fmt: skip


def method_node(method: str):
    """The node that trains and evaluates `method` for every seed of the comparison."""

    def node(task: DatasetDescription, tables: PlayTables, bins: ActionBins, goal_sets: dict, run_dir: Path,
             train_params: dict[str, Any], params: dict[str, Any]) -> dict:  # fmt: skip
        return _run_method(method, task, tables, bins, goal_sets, run_dir,
                           TrainStageConfig.from_params(train_params).recipe, params)  # fmt: skip

    node.__name__ = f"run_{method}"
    return node


def visual_method_node(method: str):
    """The same on the encode stage's camera features: `method` learns from the encoded frames and
    is rolled out as a visual policy (the recipe: the train_visual one, then the method's keys)."""

    def run_visual_method(task: DatasetDescription, tables: PlayTables, bins: ActionBins, features: pa.Table,
                          encoder: VisualEncoder, goal_sets: dict, run_dir: Path, train_params: dict[str, Any],
                          visual_params: dict[str, Any], params: dict[str, Any]) -> dict:  # fmt: skip
        stage = VisualTrainStageConfig.from_params(train_params, visual_params)
        encoder, recipe = stage.for_encoder(encoder)  # as train_visual weighs proprio
        observations = observation_rows(features, tables.steps, encoder.config)
        return _run_method(method, task, tables, bins, goal_sets, run_dir, recipe, params,
                           observations, encoder)  # fmt: skip

    run_visual_method.__name__ = f"run_visual_{method}"
    return run_visual_method


def summarize_comparison(task: DatasetDescription, params: dict[str, Any], *method_results: dict):
    """The table, rebuilt from the parent run's child runs in MLflow (not from the JSON files)."""
    return _summarize(task, params, method_results, f"{task.name}: goal-conditioned score per method")


def summarize_visual_comparison(task: DatasetDescription, params: dict[str, Any], goal_sets: dict,
                                *method_results: dict):  # fmt: skip
    """The same for the comparison on camera features, with the dataset's per-kind tables
    (`method_kind_tables`) where its goals have kinds."""
    return _summarize(task, params, method_results, f"{task.name} from the camera: goal-conditioned score per method",
                      {k: GoalSet.from_dict(v) for k, v in goal_sets.items()})  # fmt: skip


def _summarize(task: DatasetDescription, params: dict[str, Any], method_results: tuple[dict, ...], title: str,
               goal_sets: dict[str, GoalSet] | None = None):  # fmt: skip
    paper = {r["method"]: params["methods"].get(r["method"], {}).get("paper_score") for r in method_results}
    trials = (
        kind_trials(goal_sets, int(params["common"]["evaluate"]["rollouts_per_goal"])) if goal_sets else None
    )
    table, markdown, figure, metrics, parent = summarize(method_results, list(params["common"]["seeds"]), paper,
                                                         title, task.max_score, trials, task.method_kind_tables)  # fmt: skip
    return (
        table,
        markdown,
        figure,
        {"parent_run_id": parent, **json_metrics(metrics)},
        mlflow_metrics(metrics),
    )
