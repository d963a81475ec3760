"""A comparison as its stages run it: one method's seeds under the comparison's MLflow parent
run, resumed (a seed already logged with the method's settings is reused, the others train and
are logged as each ends), and the table rebuilt from the parent's child runs."""

from __future__ import annotations

import hashlib
import logging
import shutil
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa
from mlflow.tracking import MlflowClient

from cbet_pipeline.comparison.methods import MethodSpec, SeedRecord, run_seeds
from cbet_pipeline.comparison.plots import plot_comparison
from cbet_pipeline.comparison.runs import log_seed_run, parent_run, records_from_child_runs, reusable_records
from cbet_pipeline.comparison.statistics import comparison_id, summary_table, table_markdown
from cbet_pipeline.encoders.features import VisualEncoder
from cbet_pipeline.envs.task import DatasetDescription, MethodKindTables
from cbet_pipeline.evaluation.goals import GoalSet
from cbet_pipeline.evaluation.run import EvaluateConfig
from cbet_pipeline.tracking.runs import active_experiment_id, annotate_run

log = logging.getLogger(__name__)
VISUAL_PREFIX = "visual-"  # comparison ids (and parent run names) of comparisons on camera features
TABLE_METRICS = ("heldout_goal_score", "ci95_low", "ci95_high", "train_goal_score", "heldout_mode_entropy")


def comparison_key(episodes: pa.Table, goal_sets: dict[str, GoalSet], common: dict[str, Any],
                   bin_centers: np.ndarray, observations: Any = None) -> str:  # fmt: skip
    """The comparison's id: its settings, episodes, goal sets and action bins, and on camera
    features the observations themselves (another encode, or the speed beside the camera, is
    another comparison). Seeds are reused within one id, so all that a seed learnt from is in it."""
    centers = np.ascontiguousarray(bin_centers, dtype=np.float64)
    data = "\n".join(episodes.column("episode_name").to_pylist())
    data += f"\nbins {centers.shape} " + hashlib.sha256(centers.tobytes()).hexdigest()
    if observations is not None:
        data += "\n" + observations.digest()
    prefix = VISUAL_PREFIX if observations is not None else ""
    return prefix + comparison_id(common, hashlib.sha256(data.encode()).hexdigest()[:16], goal_sets)


def run_method(task: DatasetDescription, spec: MethodSpec, steps: pa.Table, episodes: pa.Table, bin_centers: np.ndarray,
               goal_sets: dict[str, GoalSet], evaluate: EvaluateConfig, run_dir: Path, common: dict[str, Any],
               method_names: list[str], observations: Any = None, encoder: VisualEncoder | None = None) -> dict:  # fmt: skip
    """Every seed of `spec` (`common.seeds`, `common.parallel_seeds` at once), as child runs of
    the comparison's parent run (`common` identifies it); the stage's result: the ids and every
    seed's metrics."""
    client = MlflowClient()
    experiment = active_experiment_id(client)
    cid = comparison_key(
        episodes, goal_sets, common, bin_centers, observations if encoder is not None else None
    )
    parent = parent_run(client, experiment, cid, {"methods": method_names})
    if run_dir.exists():
        shutil.rmtree(run_dir)  # policies of an earlier comparison would mislead
    seeds, parallel = [int(s) for s in common["seeds"]], int(common.get("parallel_seeds", 1))
    done = reusable_records(client, experiment, parent, spec.as_run(parallel), seeds,
                            {s: run_dir / f"seed{s}" for s in seeds})  # fmt: skip
    if done:
        log.info("%s: seeds %s already in comparison %s with these settings, not trained again", spec.name,
                 sorted(done), cid)  # fmt: skip

    def log_seed(record: SeedRecord) -> None:
        run_id = log_seed_run(client, experiment, parent, spec, record)
        log.info("%s seed %d: heldout_goal_score %.3f (MLflow run %s)", spec.name, record.seed,
                 record.metrics["heldout_goal_score"], run_id)  # fmt: skip
        done[record.seed] = (run_id, record)

    if todo := [s for s in seeds if s not in done]:
        run_seeds(task, spec, todo, steps, episodes, bin_centers, goal_sets, evaluate, run_dir, parallel=parallel,
                  videos_for_first_seed=seeds[0] not in done, observations=observations, encoder=encoder,
                  on_record=log_seed)  # fmt: skip
    return {"method": spec.name, "comparison_id": cid, "parent_run_id": parent,
            "seeds": [{"seed": s, "run_id": done[s][0], "metrics": done[s][1].metrics} for s in seeds]}  # fmt: skip


def kind_trials(goal_sets: dict[str, GoalSet], rollouts_per_goal: int) -> dict[str, dict[str, int]]:
    """Per goal set whose goals have kinds, each kind's rollouts per seed."""
    return {name: {k: n * rollouts_per_goal for k, n in Counter(g.kind).items()}
            for name, g in goal_sets.items() if g.kind is not None}  # fmt: skip


def kind_tables_markdown(records: list[SeedRecord], methods: list[str], trials: dict[str, dict[str, int]],
                         render: MethodKindTables) -> str:  # fmt: skip
    """The dataset's per-kind tables (`render`, a row per method) of every goal set in `trials`
    whose kinds' scores (`<set>_<kind>_goal_score`) every record has; a set not evaluated is left out."""
    parts = []
    for name, kinds in trials.items():
        scores = {m: {k: [r.metrics.get(f"{name}_{k}_goal_score") for r in records if r.method == m] for k in kinds}
                  for m in methods}  # fmt: skip
        if all(v is not None for per_kind in scores.values() for seeds in per_kind.values() for v in seeds):
            parts.append(f"### {name} goals, per goal kind\n\n{render(scores, kinds)}")
    return "\n".join(parts)


def summarize(method_results: tuple[dict, ...], seeds: list[int], paper_scores: dict[str, float | None], title: str,
              max_score: float, trials: dict[str, dict[str, int]] | None = None,
              method_kind_tables: MethodKindTables | None = None) -> tuple[pd.DataFrame, str, Any, dict[str, float], str]:  # fmt: skip
    """The table (and its Markdown, chart and flat metrics) rebuilt from the comparison's child
    runs in MLflow, not from the stages' JSON files; the parent run gets the metrics and the
    table as its note. Every method must have every seed. With goal kinds' `trials` and the
    dataset's `method_kind_tables`, the Markdown also has those tables (the visual kitchen's
    Tables 4 and 5 per method). Returns the table, its Markdown, the chart, the flat metrics
    ("<method>.<metric>") and the parent run's id."""
    parents = {r["parent_run_id"] for r in method_results}
    if len(parents) != 1:
        raise ValueError(
            f"method results belong to different comparisons {sorted(parents)}: re-run the methods"
        )
    parent = parents.pop()
    client = MlflowClient()
    experiment = client.get_run(parent).info.experiment_id
    methods = [r["method"] for r in method_results]
    records = [r for r in records_from_child_runs(client, experiment, parent) if r.method in methods]
    missing = [
        (m, s) for m in methods for s in seeds if not any(r.method == m and r.seed == s for r in records)
    ]
    if missing:
        raise ValueError(f"MLflow has no child runs for {missing} under comparison run {parent}")
    records = [r for r in records if r.seed in set(seeds)]
    table = summary_table(records, methods, paper_scores)
    markdown = table_markdown(table)
    if trials and method_kind_tables is not None:
        markdown += "\n\n" + kind_tables_markdown(records, methods, trials, method_kind_tables)
    log.info("comparison (MLflow parent run %s):\n%s", parent, markdown)
    metrics = {f"{r.method}.{k}": getattr(r, k) for r in table.itertuples(index=False) for k in TABLE_METRICS}
    annotate_run(client, parent, metrics, note=markdown)
    return table, markdown, plot_comparison(table, title, max_score), metrics, parent
