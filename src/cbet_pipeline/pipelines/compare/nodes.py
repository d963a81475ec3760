"""Nodes of the `compare` pipeline: parameters in, library calls, MLflow child runs, tables out."""

from __future__ import annotations

import hashlib
import logging
import shutil
from pathlib import Path
from typing import Any

import pyarrow as pa
from mlflow.tracking import MlflowClient

from cbet_pipeline.comparison import (
    MethodSpec,
    comparison_id,
    log_seed_run,
    parent_run,
    plot_comparison,
    records_from_child_runs,
    reusable_records,
    run_seeds,
    summary_table,
    table_markdown,
)
from cbet_pipeline.data.tables import PlayTables
from cbet_pipeline.encoders.features import VisualEncoder, observation_rows
from cbet_pipeline.envs.task import DatasetDescription
from cbet_pipeline.evaluation.goals import GoalSet
from cbet_pipeline.evaluation.run import EvaluateConfig, select_goal_sets
from cbet_pipeline.fitting import TrainingRecipe, training_recipe, visual_training_recipe
from cbet_pipeline.metrics import json_metrics
from cbet_pipeline.models.bins import ActionBins
from cbet_pipeline.pipelines import config_from_params, mlflow_metrics
from cbet_pipeline.tracking import active_experiment_id, annotate_run

log = logging.getLogger(__name__)
VISUAL_PREFIX = "visual-"  # comparison ids (and parent run names) of comparisons on camera features


def build_comparison_goals(task: DatasetDescription, tables: PlayTables, params: dict[str, Any]) -> dict:
    """The goal sets every method is evaluated on, saved once (G frames; shorter-goal methods use the last ones)."""
    c = params["common"]
    sets = select_goal_sets(task, tables.steps, tables.episodes, c["num_goals"], c["goal_length"], c["goal_seed"])
    return {k: g.to_dict() for k, g in sets.items()}


def _comparison(episodes: pa.Table, goal_sets: dict[str, GoalSet], common: dict, prefix: str = "",
                observations=None) -> str:  # fmt: skip
    """The comparison's id: its settings, episodes and goal sets, and on camera features the
    observations themselves (another encode, or the speed beside the camera, is another comparison)."""
    data = "\n".join(episodes.column("episode_name").to_pylist())
    if observations is not None:
        data += "\n" + observations.digest()
    return prefix + comparison_id(common, hashlib.sha256(data.encode()).hexdigest()[:16], goal_sets)


def _run_method(method: str, task: DatasetDescription, tables: PlayTables, bins: ActionBins, goal_sets: dict,
                run_dir: Path, recipe: TrainingRecipe, params: dict[str, Any], observations=None,
                encoder: VisualEncoder | None = None) -> dict:  # fmt: skip
    """Every seed of `method`, logged as child runs of the comparison's parent run."""
    steps, episodes = tables.steps, tables.episodes
    common = params["common"]
    if method not in params["methods"]:
        raise KeyError(f"the comparison parameters have no method {method!r} (they have {sorted(params['methods'])})")
    spec = MethodSpec.from_params(method, params["methods"][method], recipe, common)
    sets = {k: GoalSet.from_dict(v) for k, v in goal_sets.items()}
    evaluate = config_from_params(EvaluateConfig, common["evaluate"])
    client = MlflowClient()
    experiment = active_experiment_id(client)
    visual = encoder is not None
    cid = _comparison(episodes, sets, common, VISUAL_PREFIX if visual else "", observations if visual else None)
    parent = parent_run(client, experiment, cid, {"methods": list(params["methods"])})
    if run_dir.exists():
        shutil.rmtree(run_dir)  # policies of an earlier comparison would mislead
    all_seeds, parallel = [int(s) for s in common["seeds"]], int(common.get("parallel_seeds", 1))
    done = reusable_records(client, experiment, parent, spec.as_run(parallel), all_seeds,
                            {s: run_dir / f"seed{s}" for s in all_seeds})  # fmt: skip
    if done:
        log.info("%s: seeds %s already in comparison %s with these settings, not trained again", method,
                 sorted(done), cid)  # fmt: skip

    def log_seed(record) -> None:
        run_id = log_seed_run(client, experiment, parent, spec, record)
        log.info("%s seed %d: heldout_goal_score %.3f (MLflow run %s)", method, record.seed,
                 record.metrics["heldout_goal_score"], run_id)  # fmt: skip
        done[record.seed] = (run_id, record)

    if todo := [s for s in all_seeds if s not in done]:
        run_seeds(task, spec, todo, steps, episodes, bins.centers, sets, evaluate, run_dir, parallel=parallel,
                  videos_for_first_seed=all_seeds[0] not in done, observations=observations, encoder=encoder,
                  on_record=log_seed)  # fmt: skip
    seeds = [{"seed": s, "run_id": done[s][0], "metrics": done[s][1].metrics} for s in all_seeds]
    return {"method": method, "comparison_id": cid, "parent_run_id": parent, "seeds": seeds}


def method_node(method: str):
    """The node that trains and evaluates `method` for every seed of the comparison."""

    def run_method(task: DatasetDescription, tables: PlayTables, bins: ActionBins, goal_sets: dict, run_dir: Path,
                   train_params: dict[str, Any], params: dict[str, Any]) -> dict:  # fmt: skip
        return _run_method(method, task, tables, bins, goal_sets, run_dir, training_recipe(train_params), params)

    run_method.__name__ = f"run_{method}"
    return run_method


def visual_method_node(method: str):
    """The same on the encode stage's camera features: `method` learns from the encoded frames and
    is rolled out as a visual policy (the recipe: the train_visual one, then the method's keys)."""

    def run_visual_method(task: DatasetDescription, tables: PlayTables, bins: ActionBins, features: pa.Table,
                          encoder: VisualEncoder, goal_sets: dict, run_dir: Path, train_params: dict[str, Any],
                          visual_params: dict[str, Any], params: dict[str, Any]) -> dict:  # fmt: skip
        encoder = encoder.with_proprio_repeat(visual_params.get("proprio_repeat"))  # as train_visual weighs it
        observations = observation_rows(features, tables.steps, encoder.config)
        recipe = visual_training_recipe(train_params, visual_params, encoder)
        return _run_method(method, task, tables, bins, goal_sets, run_dir, recipe, params, observations, encoder)

    run_visual_method.__name__ = f"run_visual_{method}"
    return run_visual_method


def summarize_comparison(task: DatasetDescription, params: dict[str, Any], *method_results: dict):
    """The table, rebuilt from the parent run's child runs in MLflow (not from the JSON files)."""
    return _summarize(task, params, method_results, f"{task.name}: goal-conditioned score per method")


def summarize_visual_comparison(task: DatasetDescription, params: dict[str, Any], *method_results: dict):
    """The same for the comparison on camera features."""
    return _summarize(task, params, method_results, f"{task.name} from the camera: goal-conditioned score per method")


def _summarize(task: DatasetDescription, params: dict[str, Any], method_results: tuple[dict, ...], title: str):
    parents = {r["parent_run_id"] for r in method_results}
    if len(parents) != 1:
        raise ValueError(f"method results belong to different comparisons {sorted(parents)}: re-run the methods")
    parent = parents.pop()
    client = MlflowClient()
    experiment = client.get_run(parent).info.experiment_id
    methods = [r["method"] for r in method_results]
    records = [r for r in records_from_child_runs(client, experiment, parent) if r.method in methods]
    seeds = set(params["common"]["seeds"])
    missing = [(m, s) for m in methods for s in seeds if not any(r.method == m and r.seed == s for r in records)]
    if missing:
        raise ValueError(f"MLflow has no child runs for {missing} under comparison run {parent}")
    records = [r for r in records if r.seed in seeds]
    table = summary_table(records, methods, {m: params["methods"].get(m, {}).get("paper_score") for m in methods})
    markdown = table_markdown(table)
    log.info("comparison (MLflow parent run %s):\n%s", parent, markdown)
    figure = plot_comparison(table, title, task.max_score)
    metrics = {f"{r.method}.{k}": getattr(r, k) for r in table.itertuples(index=False)
               for k in ("heldout_goal_score", "ci95_low", "ci95_high", "train_goal_score", "heldout_mode_entropy")}  # fmt: skip
    annotate_run(client, parent, metrics, note=markdown)
    summary = {"parent_run_id": parent, **json_metrics(metrics)}
    return table, markdown, figure, summary, mlflow_metrics(metrics)
