"""One architecture on the toy point reacher of `tests.toy_dataset`, the check every Table 3
baseline passes in the integration tests, with any model settings: how a setting moves a
method that is in its regime (GTI's KL weight, relay imitation's windows).

    python -m studies.toy_reacher --architecture gti --model '{"kl_weight": 1.0}' --seeds 0 1
    python -m studies.toy_reacher --architecture relay --model '{"window": 11, "high_horizon": 60}'

The data, training and evaluation are the integration test's (300 play episodes with 5 dwell
steps, the test's epochs (20 at batch 256 and lr 1e-3 but where a recipe says otherwise), 10 held-out goals x 2 rollouts of 40 steps);
`--model` and `--optimization` are JSON, laid over the test's recipe for the architecture. Run from the repository's
root (the toy is a module of its tests). Prints one JSON line per seed: the held-out and the
goal-removed score (of 2) and the last epoch's losses.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from cbet_pipeline.data.ingest import IngestConfig, ingest_recordings
from cbet_pipeline.evaluation.run import EvaluateConfig, evaluate_goal_conditioned
from cbet_pipeline.fitting import TrainingRecipe
from studies.records import RecordLines
from tests.integration.test_table3_baselines import RECIPES
from tests.toy_dataset import TOY, collect


def toy_play_tables():
    """The integration test's play: 300 episodes with 5 dwell steps, ingested."""
    with tempfile.TemporaryDirectory(prefix="toy-reacher-") as folder:
        raw = Path(folder) / "raw"
        collect(raw, {"num_episodes": 300, "max_steps": 60, "seed": 0, "dwell_steps": 5})
        return ingest_recordings(raw, IngestConfig(workers=1))


def add_recipe_arguments(parser: argparse.ArgumentParser) -> None:
    """The settings laid over the test's recipe: --model, --epochs, --optimization, --threads."""
    parser.add_argument("--model", type=json.loads, default={}, help="JSON model settings over the test's")
    parser.add_argument("--epochs", type=int, default=None, help="default: the test recipe's")
    parser.add_argument(
        "--optimization", type=json.loads, default={}, help="JSON optimisation settings over the test's"
    )
    parser.add_argument("--threads", type=int, default=1)


def toy_recipe(architecture: str, args: argparse.Namespace) -> TrainingRecipe:
    """The integration test's recipe for `architecture` with the arguments' settings laid over."""
    base = RECIPES[architecture]
    epochs = {} if args.epochs is None else {"epochs": args.epochs}
    return TrainingRecipe(
        architecture=base.architecture,
        goal_rule=base.goal_rule,
        model={**base.model, **args.model},
        optimization={**base.optimization, **epochs, **args.optimization, "num_threads": args.threads},
    ).for_dataset(TOY)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--architecture", required=True, choices=sorted(RECIPES))
    add_recipe_arguments(parser)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--out", type=Path, default=None, help="also write the JSON lines here")
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    tables = toy_play_tables()
    recipe = toy_recipe(args.architecture, args)
    config = EvaluateConfig(num_goals=10, rollouts_per_goal=2, max_steps=40, workers=1, videos=0,
                            train_reference=False, scripted_reference=False)  # fmt: skip
    lines = RecordLines()
    for seed in args.seeds:
        t0 = time.perf_counter()
        fitted = recipe.fit(
            tables.steps, tables.episodes, np.zeros((1, TOY.action_dim), np.float32), seed=seed
        )
        metrics = evaluate_goal_conditioned(fitted.policy, TOY, tables.steps, tables.episodes, config).metrics
        last = fitted.result.history[-1]
        lines.add({
            "architecture": args.architecture, "model": recipe.model, "optimization": recipe.optimization,
            "seed": seed,
            "heldout_goal_score": metrics["heldout_goal_score"],
            "unconditional_goal_score": metrics["unconditional_goal_score"],
            **{k: round(v, 5) for k, v in last.items() if k.startswith(("train_", "validation_"))},
            "wall_s": round(time.perf_counter() - t0, 1),
        })  # fmt: skip
    lines.write(args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
