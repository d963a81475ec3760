"""A trained policy's goal-conditioned scores at several sampling temperatures.

    python -m studies.sampling_temperature --dataset fork --policy data/06_models/fork/cbet \
        --temperatures 1.0 0.3 0.05
    python -m studies.sampling_temperature --dataset fork --policy data/06_models/fork/visual_cbet
    python -m studies.sampling_temperature --dataset kitchen_visual \
        --policy data/06_models/kitchen_visual/visual_cbet --temperatures 0.2 --heldout-only

C-BeT samples an action bin from its softmax at every step (temperature 1, as the authors do);
a lower temperature trades the diversity of play for steadier control. This rolls the saved
policy (a state policy or a visual one, whichever the folder holds) out on the evaluate
stage's goal sets at each temperature, with the evaluate (or evaluate_visual) parameters of
conf/base, and prints one JSON line of scores per temperature and the runs' tables by goal
condition; nothing in the catalog changes.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

from cbet_pipeline.data.tables import read_mapped_table, read_play_tables
from cbet_pipeline.encoders.features import FeatureMaps
from cbet_pipeline.envs.registry import dataset_description
from cbet_pipeline.evaluation.run import EvaluateConfig, evaluate_goal_conditioned
from cbet_pipeline.policy import VisualPolicy, load_policy
from studies.parameters import DATASET, stage_parameters
from studies.records import RecordLines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--root", type=Path, default=Path.cwd(), help="a project that has trained the policy")
    parser.add_argument("--dataset", default=DATASET)
    parser.add_argument("--policy", type=Path, required=True, help="a policy folder (state or visual)")
    parser.add_argument("--temperatures", type=float, nargs="+", default=[1.0, 0.3, 0.05])
    parser.add_argument("--heldout-only", action="store_true",
                        help="the held-out goals alone (no training-goal run, no goal-removed reference)")  # fmt: skip
    parser.add_argument("--out", type=Path, default=None, help="also write the JSON lines here")
    args = parser.parse_args(argv)
    root, dataset = args.root, args.dataset
    tables = read_play_tables(root / f"data/02_intermediate/{dataset}")
    # what the policy observes is the same at every temperature: read it once
    first = load_policy(args.policy)
    stage, observations = "evaluate", None
    if isinstance(first, VisualPolicy):
        stage = "evaluate_visual"
        features = read_mapped_table(root / f"data/04_feature/{dataset}/step_features.arrow")
        maps = (
            FeatureMaps.load(root / f"data/04_feature/{dataset}/feature_maps") if first.reads_maps else None
        )
        observations = first.observations_of(features, tables.steps, maps)
    config = dataclasses.replace(EvaluateConfig(**stage_parameters(root, stage, dataset=dataset)), videos=0,
                                 scripted_reference=False)  # fmt: skip
    if args.heldout_only:
        config = dataclasses.replace(config, train_reference=False, unconditional_reference=False)
    lines = RecordLines()
    for temperature in args.temperatures:
        policy = load_policy(args.policy, temperature=temperature)
        t0 = time.perf_counter()
        report = evaluate_goal_conditioned(policy, dataset_description(dataset), tables.steps, tables.episodes, config,
                                           None, observations)  # fmt: skip
        scores = {k: v for k, v in report.metrics.items() if k.endswith("goal_score")}
        lines.add({"temperature": temperature, **scores, "wall_s": time.perf_counter() - t0})
        print(report.confusion_markdown(), flush=True)
    lines.write(args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
