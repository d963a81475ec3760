"""Issue 11, item 4: fine-tune ResNet-18's last stage jointly with the keypoint C-BeT.

    python -m studies.layer4_finetune --root . --epochs 1

On a project that has run the visual chain (`encode`; the keypoint policy is trained here if
`--warm-start` names none):

1. every frame's layer3 map (256 x 6 x 6 at 96 px) per camera, from the saved encoders, cached
   under `--out` (the encode stage stores layer4's);
2. a keypoint C-BeT on the cached layer4 maps (`conf/keypoints`), or the one `--warm-start` names;
3. the same policy with a trainable copy of each camera's layer4 between the cached layer3 map
   and its keypoint head, started from the encoder's layer4 and the warm policy's weights,
   fine-tuned through the C-BeT loss (layer4 at `--stage-lr-scale` of the policy's learning
   rate, each cached map shifted by up to `--map-shift` cells while training);
4. the held-out goal score (50 goals x 2 rollouts, `evaluate_visual`'s settings) and the
   trained keypoints' block read-out of both policies.

Warm-starting is what makes this fit 2 cores: a step through layer4 costs about 50x a step on
cached maps. Each policy is one MLflow run (experiment `cbet_pipeline`, tag
`cbet.study=layer4_finetune`); one JSON line per policy is printed and written to
`--out/results.jsonl`.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import mlflow
import torch

from cbet_pipeline.data.tables import PlayTables, read_mapped_table, read_play_tables
from cbet_pipeline.encoders.features import FeatureMaps, VisualEncoder, embed_steps, proprio_matrix
from cbet_pipeline.envs.registry import dataset_description
from cbet_pipeline.evaluation.readout import trained_keypoint_readout
from cbet_pipeline.evaluation.run import EvaluateConfig, evaluate_goal_conditioned
from cbet_pipeline.models.bins import ActionBins
from cbet_pipeline.models.keypoint_cbet import KeypointCBeT
from cbet_pipeline.pipelines.train.config import VisualTrainStageConfig
from cbet_pipeline.policy import VisualPolicy
from studies.parameters import DATASET, stage_parameters


def layer3_maps(tables: PlayTables, raw_root: Path, at_layer3: VisualEncoder, directory: Path) -> FeatureMaps:
    """Every row's layer3 maps per camera (`at_layer3`: the encoder with `map_stage: layer3`),
    loaded from `directory` or computed and saved there."""
    if (directory / "feature_maps.json").is_file():
        maps = FeatureMaps.load(directory)
        maps.check_rows(tables.steps, str(directory))
        return maps
    _, maps = embed_steps(tables.steps, raw_root, at_layer3)
    maps.save(directory)
    return maps


def warm_start(warm: KeypointCBeT, encoder: VisualEncoder):
    """The `before_training` hook that starts a layer4-trainable model from `warm`'s trunk and
    heads and each camera's encoder layer4."""

    def load(model: KeypointCBeT) -> None:
        missing, unexpected = model.load_state_dict(warm.state_dict(), strict=False)
        if unexpected or any(not name.startswith("stages.") for name in missing):
            raise ValueError(
                f"the warm-start policy does not fit: missing {missing}, unexpected {unexpected}"
            )
        for camera in model.config.cameras:
            stage = getattr(encoder.backbones[camera], model.config.trainable_stage)
            model.load_stage_weights(camera, stage.state_dict())

    return load


def evaluate(policy: VisualPolicy, tables: PlayTables, observations, params: dict, goal_seed: int) -> dict:
    config = dataclasses.replace(
        EvaluateConfig(**params), seed=goal_seed, videos=0, unconditional_reference=False
    )
    t0 = time.perf_counter()
    metrics = evaluate_goal_conditioned(
        policy, dataset_description(DATASET), tables.steps, tables.episodes, config, None, observations
    ).metrics
    return {"heldout_goal_score": metrics["heldout_goal_score"], "train_goal_score": metrics["train_goal_score"],
            "goal_seed": goal_seed, "evaluate_wall_s": time.perf_counter() - t0}  # fmt: skip


def run_variant(name: str, policy: VisualPolicy, tables, features, maps, fit_metrics: dict, run_params: dict,
                evaluate_params: dict, goal_seeds: list[int]) -> dict:  # fmt: skip
    """Read-out and goal scores of one policy, logged as one MLflow run."""
    with mlflow.start_run(run_name=f"layer4_finetune.{name}", tags={"cbet.study": "layer4_finetune"}):
        mlflow.log_params({k: str(v) for k, v in run_params.items()})
        observations = policy.observations_of(features, tables.steps, maps)
        readout = trained_keypoint_readout(dataset_description(DATASET), policy, features, maps, tables.steps, tables.episodes,
                                           observations=observations)  # fmt: skip
        result = {"variant": name, **fit_metrics,
                  **{f"keypoints.{k}.probe_block_xy_mae_m": v for k, v in readout.items()}}  # fmt: skip
        for seed in goal_seeds:
            scores = evaluate(policy, tables, observations, evaluate_params, seed)
            suffix = "" if seed == goal_seeds[0] else f".goal_seed_{seed}"
            result.update({f"{k}{suffix}": v for k, v in scores.items() if k != "goal_seed"})
        result["goal_seeds"] = goal_seeds
        mlflow.log_metrics({k: float(v) for k, v in result.items() if isinstance(v, (int, float))})
    return result


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--root", type=Path, default=Path.cwd(), help="a project that has run encode")
    parser.add_argument(
        "--out",
        type=Path,
        default=None,
        help=f"default: <root>/data/07_model_output/{DATASET}/layer4_finetune",
    )
    parser.add_argument(
        "--warm-start", type=Path, default=None, help="a saved keypoint visual policy (layer4 maps)"
    )
    parser.add_argument("--epochs", type=int, default=1, help="fine-tuning epochs through layer4")
    parser.add_argument("--lr", type=float, default=1e-4, help="the trunk's and heads' peak learning rate")
    parser.add_argument("--stage-lr-scale", type=float, default=0.1, help="layer4's learning rate over --lr")
    parser.add_argument(
        "--map-shift", type=float, default=0.25, help="random shift of the cached maps, in cells"
    )
    parser.add_argument("--warmup-steps", type=int, default=50)
    parser.add_argument("--goal-seeds", type=int, nargs="+", default=[0])
    parser.add_argument(
        "--env", default=None, help="a Kedro environment overlaid on base and keypoints (e.g. tiny)"
    )
    parser.add_argument(
        "--skip-warm-evaluation", action="store_true", help="only evaluate the fine-tuned policy"
    )
    args = parser.parse_args(argv)
    root = args.root.resolve()
    out = args.out or root / f"data/07_model_output/{DATASET}/layer4_finetune"
    out.mkdir(parents=True, exist_ok=True)
    mlflow.set_tracking_uri(f"sqlite:///{root / 'mlflow.db'}")
    mlflow.set_experiment("cbet_pipeline")

    envs = ["keypoints", *([args.env] if args.env else [])]
    params = stage_parameters(root, "train_visual", envs)
    recipe = VisualTrainStageConfig.from_params(stage_parameters(root, "train", envs[1:]), params).recipe
    evaluate_params = stage_parameters(root, "evaluate_visual", envs)
    tables = read_play_tables(root / f"data/02_intermediate/{DATASET}")
    features = read_mapped_table(root / f"data/04_feature/{DATASET}/step_features.arrow")
    encoder = VisualEncoder.load(root / f"data/06_models/{DATASET}/visual_encoder")
    encoder = encoder.with_proprio_repeat(int(params["proprio_repeat"]))
    bins = ActionBins.from_dict(
        json.loads((root / f"data/06_models/{DATASET}/bins/action_bins.json").read_text())
    )
    low = proprio_matrix(features, tables.steps, encoder.config)
    lines = []

    def fit(model_params: dict, optimization: dict, maps: FeatureMaps, hook=None):
        t0 = time.perf_counter()
        variant = dataclasses.replace(recipe, model=model_params, optimization=optimization)
        fitted = variant.fit(tables.steps, tables.episodes, bins.centers, observations=low,
                             maps={c: maps.maps[c] for c in encoder.cameras}, before_training=hook)  # fmt: skip
        last = fitted.result.history[-1]
        return fitted.policy, {"train_wall_s": time.perf_counter() - t0, "samples_per_s": fitted.result.samples_per_s,
                               "s_per_step": optimization["batch_size"] / fitted.result.samples_per_s,
                               **{k: v for k, v in last.items() if k.startswith("validation_")}}  # fmt: skip

    # the encode stage's layer4 maps (966 MB at the default scale), read only if the warm policy needs them
    layer4 = None
    if args.warm_start is None or not args.skip_warm_evaluation:
        layer4 = FeatureMaps.load(root / f"data/04_feature/{DATASET}/feature_maps")
    if args.warm_start is not None:
        warm = VisualPolicy.load(args.warm_start)
        warm_metrics: dict = {"warm_start": str(args.warm_start)}
    else:
        policy, warm_metrics = fit(dict(recipe.model), dict(recipe.optimization), layer4)
        warm = VisualPolicy(policy, encoder)
        warm.save(out / "keypoint_policy")
    if not args.skip_warm_evaluation:
        lines.append(run_variant("keypoint_layer4_maps", warm, tables, features, layer4, warm_metrics,
                                 {"architecture": recipe.architecture, **recipe.model}, evaluate_params, args.goal_seeds))  # fmt: skip
        print(json.dumps(lines[-1]), flush=True)
    del layer4

    at_layer3 = dataclasses.replace(encoder, config=dataclasses.replace(encoder.config, map_stage="layer3"))
    maps = layer3_maps(tables, root / f"data/01_raw/{DATASET}", at_layer3, out / "layer3_maps")
    model_params = {**recipe.model, "trainable_stage": "layer4", "stage_lr_scale": args.stage_lr_scale,
                    "stage_precision": "auto", "map_shift": args.map_shift}  # fmt: skip
    optimization = {
        **recipe.optimization,
        "epochs": args.epochs,
        "lr": args.lr,
        "warmup_steps": args.warmup_steps,
    }
    policy, tuned_metrics = fit(model_params, optimization, maps, warm_start(warm.policy.model, encoder))
    tuned = VisualPolicy(policy, at_layer3)
    tuned.save(out / "finetuned_policy")
    lines.append(run_variant("layer4_finetuned", tuned, tables, features, maps, tuned_metrics,
                             {**model_params, **{f"optimization.{k}": v for k, v in optimization.items()}},
                             evaluate_params, args.goal_seeds))  # fmt: skip
    print(json.dumps(lines[-1]), flush=True)
    with open(out / "results.jsonl", "a") as f:
        f.writelines(json.dumps(line) + "\n" for line in lines)
    return 0


if __name__ == "__main__":
    torch.set_num_threads(2)
    raise SystemExit(main())
