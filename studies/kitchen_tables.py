"""The paper's Tables 4 and 5 from the visual kitchen's saved rollouts, its figures beside:

    python -m studies.kitchen_tables --root .                 # evaluate_visual's runs
    python -m studies.kitchen_tables --root . --scenes        # evaluate_visual_scenes' (distractors)

Reads `data/08_reporting/<dataset>/visual/evaluation_rollouts.csv` (or `visual_scenes/`) and the
goal sets the rollouts were conditioned on, counts what each goal kind got done
(`evaluation.metrics.outcomes_by_kind`) and prints, per run (train: the play's own
conditionals, the paper's; heldout: fresh sequences, the unseen conditionings; a scene
variant), the two tables in the paper's form (the dataset's `kind_tables`). Nothing is written.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pandas as pd

from cbet_pipeline.envs.registry import dataset_description
from cbet_pipeline.envs.task import DatasetDescription
from cbet_pipeline.evaluation.metrics import outcomes_by_kind


def run_tables(
    rollouts: pd.DataFrame, goal_sets: dict[str, list[str]], task: DatasetDescription
) -> dict[str, str]:
    """{run: the tables} for every run of `rollouts` whose goal set's kinds are in `goal_sets`,
    in the form the dataset's benchmark reports them (`task.kind_tables`)."""
    if task.kind_tables is None:
        raise ValueError(f"dataset {task.name!r} has no benchmark tables (kind_tables)")
    outcome_names = task.outcome_names
    out = {}
    for run, frame in rollouts.groupby("run", sort=False):
        kinds = goal_sets["heldout" if run in ("heldout", "unconditional") else "train"]
        kind = [kinds[i] for i in frame["goal_index"]]
        table = outcomes_by_kind(kind, frame[[f"goal_{n}" for n in outcome_names]].to_numpy(),
                                 frame[list(outcome_names)].to_numpy(), frame["score"].to_numpy(), outcome_names)  # fmt: skip
        out[str(run)] = task.kind_tables(table)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--root", type=Path, default=Path("."))
    parser.add_argument("--dataset", default="kitchen_visual")
    parser.add_argument(
        "--scenes", action="store_true", help="evaluate_visual_scenes' rollouts (distractors)"
    )
    args = parser.parse_args(argv)
    task = dataset_description(args.dataset)
    reports = args.root / "data/08_reporting" / args.dataset
    rollouts = pd.read_csv(
        reports / ("visual_scenes" if args.scenes else "visual") / "evaluation_rollouts.csv"
    )
    goal_sets = {}
    for name in ("heldout", "train"):
        path = reports / "visual" / f"goal_set_{name}.json"
        if path.exists():
            goal_sets[name] = [g["kind"] for g in json.loads(path.read_text())["goals"]]
    for run, tables in run_tables(rollouts, goal_sets, task).items():
        print(f"## {args.dataset}: {run}\n\n{tables}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
