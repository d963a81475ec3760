"""The baselines that read a compact goal space, with the full observed state instead: why ours
score above the paper's Table 3 (block push: WGCSL 0.19 against 0.10, GoFAR 0.27 against 0.04,
relay imitation 0.66 against 0.07).

    python -m studies.goal_space_ablation --root . --methods wgcsl gofar --seeds 0 1 2
    python -m studies.goal_space_ablation --root . --dataset kitchen --methods gofar --seeds 0
    python -m studies.goal_space_ablation --root . --methods ril --model '{"mixtures": 1}' --seeds 0
    python -m studies.goal_space_ablation --root . --methods play_lmp --goal-spaces compact \
        --model '{"hidden": 256}' --epochs 35 --seeds 0 --threads 1    # a larger, longer Play-LMP

In a project that has run the comparison's goal sets (`dvc repro compare_goals@<dataset>`), each
method is the comparison's own (conf/base/parameters_compare.yml: its recipe, epochs, rollouts)
with one change, `--goal-space`: `compact` is the comparison as it runs; `full` makes the
goal the policy reads (and WGCSL's and GoFAR's achieved goal; relay imitation's subgoals)
every observed state dimension (the `obs_keep` dims; a reward's threshold stays the
description's), as a goal-conditioned baseline reads a future observation when nobody defines
a goal space for it. `--model` (JSON) changes model settings besides (relay imitation's
`mixtures: 1`: one Gaussian, its mean the MSE's subgoal). The reward-rate and weight
statistics of the last epoch say what each goal space gave the method to learn from. Trains
and evaluates in this process, logs nothing to MLflow and writes no catalog output; prints one
JSON line per (method, goal space, seed).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

from cbet_pipeline.comparison.methods import MethodSpec, run_method_seed
from cbet_pipeline.configs import config_from_params
from cbet_pipeline.data.tables import read_play_tables
from cbet_pipeline.envs.registry import dataset_description
from cbet_pipeline.evaluation.goals import GoalSet
from cbet_pipeline.evaluation.run import EvaluateConfig
from cbet_pipeline.models.bins import ActionBins
from cbet_pipeline.pipelines.train.config import TrainStageConfig
from studies.parameters import DATASET, stage_parameters
from studies.records import RecordLines

GOAL_SPACES = ("compact", "full")
REPORTED = (
    "train_reward_rate",
    "train_reward_mean",
    "train_weight_mean",
    "train_weight_nonzero",
    "train_subgoal_nll",
    "train_kl",
    "validation_action_error",
)
METHODS = ("wgcsl", "gofar", "ril", "play_lmp")  # the compared methods with a goal space of their own


def method_in_goal_space(spec: MethodSpec, goal_space: str) -> MethodSpec:
    """`spec` with its goal input (and achieved goal, where it has one) the observed state, or as it is."""
    if goal_space == "compact":
        return spec
    model = spec.recipe.model
    observed = model.get("obs_keep")
    if observed is None:
        raise ValueError(
            f"{spec.name} keeps every observation dim: name them (obs_keep) for a full-state goal"
        )
    full = {"goal_keep": list(observed)}
    if "achieved_goal" in model:
        full["achieved_goal"] = list(observed)
    return dataclasses.replace(spec, recipe=spec.recipe.overridden({"model": full}))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--root", type=Path, default=Path.cwd(), help="a project that has run compare_goals")
    parser.add_argument("--dataset", default=DATASET)
    parser.add_argument("--methods", nargs="+", default=["wgcsl", "gofar"], choices=METHODS)
    parser.add_argument("--model", type=json.loads, default={}, help="JSON model settings besides")
    parser.add_argument("--goal-spaces", nargs="+", default=list(GOAL_SPACES), choices=GOAL_SPACES)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--epochs", type=int, default=None, help="default: the comparison's")
    parser.add_argument(
        "--threads", type=int, default=2, help="torch threads (1 when seeds run as processes side by side)"
    )
    parser.add_argument("--out", type=Path, default=None, help="also write the JSON lines here")
    args = parser.parse_args(argv)
    root, dataset = args.root, args.dataset
    task = dataset_description(dataset)
    compare = stage_parameters(root, "compare", dataset=dataset)
    recipe = TrainStageConfig.from_params(stage_parameters(root, "train", dataset=dataset)).recipe
    tables = read_play_tables(root / f"data/02_intermediate/{dataset}")
    bins = ActionBins.load(root / f"data/06_models/{dataset}/bins/action_bins.json")
    saved = json.loads((root / f"data/07_model_output/{dataset}/compare/goal_sets.json").read_text())
    goal_sets = {k: GoalSet.from_dict(v) for k, v in saved.items()}
    evaluate = config_from_params(EvaluateConfig, {**compare["common"]["evaluate"], "videos": 0})
    if args.threads == 1:  # a process beside others: as the comparison runs its parallel seeds
        evaluate = dataclasses.replace(evaluate, workers=1, num_threads=1)
    lines = RecordLines()
    for method in args.methods:
        spec = MethodSpec.from_params(
            method, compare["methods"][method], recipe, compare["common"]
        ).for_dataset(task)
        for goal_space in args.goal_spaces:
            variant = method_in_goal_space(spec, goal_space).with_threads(args.threads)
            if args.model:
                variant = dataclasses.replace(
                    variant, recipe=variant.recipe.overridden({"model": args.model})
                )
            if args.epochs is not None:
                variant = dataclasses.replace(
                    variant, recipe=variant.recipe.overridden({"optimization": {"epochs": args.epochs}})
                )
            for seed in args.seeds:
                t0 = time.perf_counter()
                record = run_method_seed(task, variant, seed, tables.steps, tables.episodes, bins.centers,
                                         goal_sets, evaluate)  # fmt: skip
                last = record.history[-1] if record.history else {}
                lines.add({
                    "dataset": dataset, "method": method, "goal_space": goal_space, "seed": seed,
                    "goal_keep": variant.recipe.model.get("goal_keep"), "model": args.model,
                    "heldout_goal_score": record.metrics.get("heldout_goal_score"),
                    "train_goal_score": record.metrics.get("train_goal_score"),
                    **{k: last.get(k) for k in REPORTED if k in last},
                    "wall_s": round(time.perf_counter() - t0, 1),
                })  # fmt: skip
    lines.write(args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
