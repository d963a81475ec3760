"""Goals by outcome against recorded goals, from the evaluate stage's saved rollouts.

    python -m studies.outcome_goals --dataset kitchen --policy full=/work/kit --policy outcome=/work/kit2
    python -m studies.outcome_goals --dataset blockpush --policy cbet=.

Each `--policy NAME=ROOT` is a project whose `evaluate@<dataset>` ran with `outcome_goals: true`
(its `data/08_reporting/<dataset>/evaluation_rollouts.csv`). Printed: per run (held-out goals as
recorded, the same goals by outcome, the playable outcomes with and without the goal) the mean
score with a Student-t 95% interval over goals (a goal's rollouts averaged first, so a goal
counts once), then the playable outcomes one per row, every policy side by side, marking the
outcomes no training episode reached.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

from cbet_pipeline.comparison.statistics import mean_ci95
from cbet_pipeline.data.tables import TRAIN
from cbet_pipeline.envs.registry import dataset_description
from cbet_pipeline.evaluation.goals import split_outcomes
from cbet_pipeline.evaluation.run import markdown_table

RUNS = ("heldout", "outcome", "train", "unconditional", "playable", "playable_unconditional")


def rollouts_of(root: Path, dataset: str) -> pd.DataFrame:
    path = root / "data/08_reporting" / dataset / "evaluation_rollouts.csv"
    if not path.is_file():
        raise FileNotFoundError(f"{path} is missing: run `dvc repro evaluate@{dataset}` in {root} first")
    return pd.read_csv(path)


def run_scores(rollouts: pd.DataFrame) -> pd.DataFrame:
    """One row per run: goals, rollouts, mean score and its 95% interval over goals."""
    rows = []
    for run in [r for r in RUNS if r in set(rollouts["run"])]:
        per_goal = rollouts[rollouts["run"] == run].groupby("goal_index")["score"].mean()
        mean, low, high = mean_ci95(per_goal.to_numpy())
        rows.append({"run": run, "goals": len(per_goal), "rollouts": int((rollouts["run"] == run).sum()),
                     "score": mean, "ci95_low": low, "ci95_high": high})  # fmt: skip
    return pd.DataFrame(rows).set_index("run")


def playable_table(rollouts: dict[str, pd.DataFrame], seen: pd.Series) -> pd.DataFrame:
    """Playable outcomes (rows) x policies: each policy's mean score with and without the goal."""
    columns = {}
    for name, frame in rollouts.items():
        for run, suffix in (("playable", ""), ("playable_unconditional", " (goal removed)")):
            mine = frame[frame["run"] == run]
            if len(mine):
                outcome = mine["goal_episode"].str.split("@").str[0]
                columns[f"{name}{suffix}"] = mine.groupby(outcome)["score"].mean()
    table = pd.DataFrame(columns)
    if len(table):
        table.insert(0, "in_training_play", seen.reindex(table.index))
    return table


def training_outcomes(root: Path, dataset: str) -> pd.Series:
    """Whether the training play reached each outcome, by its label (from the project's play tables)."""
    task = dataset_description(dataset)
    tables = root / "data/02_intermediate" / dataset
    steps, episodes = pq.read_table(tables / "steps.parquet"), pq.read_table(tables / "episodes.parquet")
    reached = {task.label_of(o) for o in split_outcomes(steps, episodes, task, TRAIN)}
    return pd.Series({task.label_of(np.asarray(o)): task.label_of(np.asarray(o)) in reached
                      for o in task.playable_outcomes}, dtype=bool)  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--dataset", default="kitchen")
    parser.add_argument(
        "--policy", action="append", required=True, help="NAME=ROOT, a project that ran evaluate"
    )
    parser.add_argument("--out", type=Path, default=None, help="also write the tables here (JSON)")
    args = parser.parse_args(argv)
    roots = dict(item.split("=", 1) for item in args.policy)
    rollouts = {name: rollouts_of(Path(root), args.dataset) for name, root in roots.items()}
    report = {}
    for name, frame in rollouts.items():
        scores = run_scores(frame)
        report[name] = scores.reset_index().to_dict(orient="records")
        print(f"## {name}\n\n{markdown_table(scores)}\n")
    seen = training_outcomes(Path(next(iter(roots.values()))), args.dataset)
    table = playable_table(rollouts, seen)
    if len(table):
        print(f"## playable outcomes\n\n{markdown_table(table)}\n")
        report["playable"] = table.reset_index().to_dict(orient="records")
    if args.out:
        args.out.write_text(json.dumps(report, indent=1, default=str))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
