"""Goals by outcome against recorded goals, from the evaluate stage's saved rollouts.

    python -m studies.outcome_goals --dataset kitchen --policy full=/work/kit --policy outcome=/work/kit2
    python -m studies.outcome_goals --dataset blockpush --policy cbet=.
    python -m studies.outcome_goals --dataset kitchen --policy outcome=/work/kit2 --rerun-by-outcome

With `--rerun-by-outcome` each policy is first rolled out again on the goals by outcome alone
(the held-out goals rebuilt from their outcomes, then every playable outcome), with the
evaluate stage's parameters and the current goal builder, and those runs replace the saved
rollouts' (the recorded goals and the goal-removed runs do not depend on the builder, and
their saved rollouts stay): a changed builder measured without the rest of the stage.

Each `--policy NAME=ROOT` is a project whose `evaluate@<dataset>` ran with `outcome_goals: true`
(its `data/08_reporting/<dataset>/evaluation_rollouts.csv`). Printed: per run (held-out goals as
recorded, the same goals by outcome, the playable outcomes with and without the goal) the mean
score with a Student-t 95% interval over goals (a goal's rollouts averaged first, so a goal
counts once), then the playable outcomes one per row, every policy side by side, marking the
outcomes no training episode reached.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
from kedro.config import OmegaConfigLoader

from cbet_pipeline.comparison.statistics import mean_ci95
from cbet_pipeline.configs import config_from_params
from cbet_pipeline.data.tables import TRAIN
from cbet_pipeline.envs.registry import dataset_description
from cbet_pipeline.evaluation.goals import GoalSet, outcome_of_playable_goal, split_outcomes
from cbet_pipeline.evaluation.run import (
    HELDOUT,
    OUTCOME,
    PLAYABLE,
    EvaluateConfig,
    evaluate_goal_conditioned,
    markdown_table,
    outcome_goal_sets,
)
from cbet_pipeline.policy import Policy
from cbet_pipeline.settings import CONFIG_LOADER_ARGS

RUNS = ("heldout", "outcome", "train", "unconditional", "playable", "playable_unconditional")


def rollouts_of(root: Path, dataset: str) -> pd.DataFrame:
    """The evaluate stage's rollouts (those of a `--rerun-by-outcome` where there are some)."""
    path = root / "data/08_reporting" / dataset / "evaluation_rollouts_rerun.csv"
    if not path.is_file():
        path = path.with_name("evaluation_rollouts.csv")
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
                outcome = mine["goal_episode"].map(outcome_of_playable_goal)
                columns[f"{name}{suffix}"] = mine.groupby(outcome)["score"].mean()
    table = pd.DataFrame(columns)
    if len(table):
        table.insert(0, "in_training_play", seen.reindex(table.index))
    return table


def rerun_by_outcome(root: Path, dataset: str, workers: int) -> None:
    """The outcome and playable runs of `root`'s evaluate stage again, written into its rollouts."""
    task = dataset_description(dataset)
    params = OmegaConfigLoader(str(root / "conf"), **CONFIG_LOADER_ARGS)["parameters"][dataset]["evaluate"]
    config = dataclasses.replace(config_from_params(EvaluateConfig, params), workers=workers, num_threads=1)
    tables = root / "data/02_intermediate" / dataset
    steps, episodes = pq.read_table(tables / "steps.parquet"), pq.read_table(tables / "episodes.parquet")
    policy = Policy.load(root / "data/06_models" / dataset / "cbet", seed=config.seed)
    heldout = GoalSet.load(root / "data/08_reporting" / dataset / "goal_set_heldout.json")
    sets = outcome_goal_sets(task, steps, episodes, heldout, policy.goal_length, config.seed)
    only = dict(
        train_reference=False,
        unconditional_reference=False,
        scripted_reference=False,
        videos=0,
        outcome_goals=False,
    )
    frames = []
    for run, per_goal in ((OUTCOME, config.rollouts_per_goal),
                          (PLAYABLE, config.playable_rollouts_per_goal or config.rollouts_per_goal)):  # fmt: skip
        if run not in sets:
            continue
        once = dataclasses.replace(
            config, rollouts_per_goal=per_goal, **only
        )  # one run: these goals as "heldout"
        report = evaluate_goal_conditioned(
            policy, task, steps, episodes, once, goal_sets={HELDOUT: sets[run]}
        )
        frame = report.rollouts_frame()
        frame["run"] = run
        frames.append(frame)
    path = root / "data/08_reporting" / dataset / "evaluation_rollouts.csv"
    saved = pd.read_csv(path)
    kept = saved[~saved["run"].isin([OUTCOME, PLAYABLE])]
    pd.concat([kept, *frames], ignore_index=True).to_csv(
        path.with_name("evaluation_rollouts_rerun.csv"), index=False
    )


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
    parser.add_argument(
        "--rerun-by-outcome", action="store_true", help="roll the goals by outcome out again first"
    )
    parser.add_argument("--workers", type=int, default=1, help="simulator processes of a rerun")
    args = parser.parse_args(argv)
    roots = dict(item.split("=", 1) for item in args.policy)
    if args.rerun_by_outcome:
        for root in roots.values():
            rerun_by_outcome(Path(root), args.dataset, args.workers)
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
