"""A trained visual policy on held-out goal sets drawn with other goal seeds.

    python -m studies.visual_goal_seeds --root . --goal-seeds 1 2
    python -m studies.visual_goal_seeds --root . --dataset fork --goal-seeds 1

The visual chain's settings were tuned on the held-out goals of seed 0 (`evaluate_visual.seed`),
so its score there is optimistic; this rolls the same policy out on goal sets drawn with
other seeds (50 held-out goals x 2 rollouts by default, as `evaluate_visual`), without
touching the catalog's outputs. Settings come from conf/base/parameters_evaluate_visual.yml;
`--env` overlays another Kedro environment's; the unconditional reference and videos are
left out, and so are the training goals. Prints one JSON line per goal seed.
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
from cbet_pipeline.policy import VisualPolicy
from studies.parameters import DATASET, stage_parameters
from studies.records import RecordLines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--root", type=Path, default=Path.cwd(), help="a project that has run the visual chain"
    )
    parser.add_argument("--dataset", default=DATASET, help="a dataset with cameras (default: blockpush)")
    parser.add_argument(
        "--policy", type=Path, default=None, help="default: data/06_models/<dataset>/visual_cbet"
    )
    parser.add_argument("--goal-seeds", type=int, nargs="+", default=[1])
    parser.add_argument(
        "--env", default=None, help="a Kedro environment whose evaluate_visual settings override base"
    )
    parser.add_argument("--out", type=Path, default=None, help="also write the JSON lines here")
    parser.add_argument(
        "--rollouts",
        type=Path,
        default=None,
        help="also write one CSV row per rollout here (outcome columns, steps), "
        "<stem>_seed<goal seed>.csv, to read how the failures end",
    )
    args = parser.parse_args(argv)
    root = args.root
    dataset = args.dataset
    params = stage_parameters(root, "evaluate_visual", [args.env] if args.env else [], dataset=dataset)
    policy = VisualPolicy.load(args.policy or root / f"data/06_models/{dataset}/visual_cbet")
    tables = read_play_tables(root / f"data/02_intermediate/{dataset}")
    features = read_mapped_table(root / f"data/04_feature/{dataset}/step_features.arrow")
    maps = FeatureMaps.load(root / f"data/04_feature/{dataset}/feature_maps") if policy.reads_maps else None
    observations = policy.observations_of(features, tables.steps, maps)
    lines = RecordLines()
    for seed in args.goal_seeds:
        config = dataclasses.replace(
            EvaluateConfig(**params),
            seed=seed,
            videos=0,
            train_reference=False,
            unconditional_reference=False,
        )
        t0 = time.perf_counter()
        report = evaluate_goal_conditioned(policy, dataset_description(dataset), tables.steps, tables.episodes, config,
                                           None, observations)  # fmt: skip
        m = report.metrics
        if args.rollouts is not None:
            args.rollouts.parent.mkdir(parents=True, exist_ok=True)
            report.rollouts_frame().to_csv(
                args.rollouts.with_name(f"{args.rollouts.stem}_seed{seed}.csv"), index=False
            )
        lines.add({
            "goal_seed": seed, "policy_seed": policy.metadata.get("seed"),
            "heldout_goal_score": m["heldout_goal_score"],
            "heldout_goals": int(len(report.goal_sets["heldout"])), "rollouts_per_goal": config.rollouts_per_goal,
            "wall_s": time.perf_counter() - t0,
            **{k: v for k, v in m.items() if k.startswith("heldout_") and k.endswith("_goal_score")},  # per goal kind
        })  # fmt: skip
    lines.write(args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
