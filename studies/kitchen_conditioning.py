"""Is the kitchen C-BeT steered by its goal, and what steers it more?

Extra tasks are free in the kitchen score and a rollout that does any four tasks scores about
2.3 of 4 by chance (4 x 4 / 7), so the score alone cannot say whether the policy follows its
goal. This study trains the kitchen train recipe (`conf/base/parameters_train.yml`) with one
change (`--variant`) and measures the conditioning two ways:

- offline, `goal_shuffle_class_loss_gap`: the validation bin-classification loss with each
  window's goal replaced by another window's, minus the loss with its own goal (0: the goal is
  ignored);
- in the simulator, on the evaluate stage's saved goal sets: the scores and
  `goal_selectivity` (how much more often a task is done when the goal has it than when it
  does not; 0: the goal is ignored).

Variants:
- `default`: the train recipe as it is;
- `goal_objects`: the goal keeps the 21 object joints only, not the arm's 9. At the end of every
  recorded episode the arm is back at its reset posture, so an evaluation goal's arm says
  nothing, while in training a random future frame's arm says where the arm is about to go;
- `episode_end`: goals are the last frames of the window's episode (what the evaluation gives)
  instead of random future frames.

Run from a project whose kitchen main job has run (`dvc repro evaluate@kitchen`):

    python -m studies.kitchen_conditioning --variant goal_objects
    python -m studies.kitchen_conditioning --policy data/06_models/kitchen/cbet  # offline gap only
    python -m studies.kitchen_conditioning --policy data/06_models/kitchen/cbet --temperature 0.5
        # the saved policy's rollouts on the saved goal sets, sampling at another temperature

It prints one JSON line and appends it to `--out`.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
from pathlib import Path

import numpy as np
import torch

from cbet_pipeline.data.tables import read_play_tables
from cbet_pipeline.data.windows import WindowSampler
from cbet_pipeline.envs.registry import dataset_description
from cbet_pipeline.evaluation.goals import GoalSet
from cbet_pipeline.evaluation.run import EvaluateConfig, evaluate_goal_conditioned
from cbet_pipeline.models.bins import ActionBins
from cbet_pipeline.models.training import batch_losses
from cbet_pipeline.models.training_data import build_training_data
from cbet_pipeline.pipelines.train.config import TrainStageConfig
from cbet_pipeline.policy import Policy
from studies.parameters import stage_parameters
from studies.records import report_record

DATASET = "kitchen"
TASK = dataset_description(DATASET)
OBJECT_DIMS = list(range(9, 30))  # the noisy observation's object joints (the arm's are 0..8)
VARIANTS: dict[str, dict] = {
    "default": {},
    "goal_objects": {"model": {"goal_keep": OBJECT_DIMS}},
    "episode_end": {"goal_rule": "episode_end"},
}


@torch.no_grad()
def goal_shuffle_gap(model: torch.nn.Module, sampler: WindowSampler, bin_centers: np.ndarray, batches: int = 40,
                     batch_size: int = 256, seed: int = 0) -> tuple[float, float]:  # fmt: skip
    """(class loss with each window's own goal, with another window's goal) over validation windows."""
    model.eval()
    centers = torch.from_numpy(np.asarray(bin_centers, np.float32))
    generator = torch.Generator().manual_seed(seed)
    own, shuffled = [], []
    for i, batch in enumerate(sampler.epoch(batch_size, generator)):
        if i >= batches:
            break
        own.append(float(batch_losses(model, batch, centers)["class_loss"]))
        other = dataclasses.replace(batch, goal=batch.goal.roll(1, dims=0))
        shuffled.append(float(batch_losses(model, other, centers)["class_loss"]))
    return float(np.mean(own)), float(np.mean(shuffled))


def saved_policy_gap(
    policy_dir: str | Path, root: str | Path = ".", goal_rule: str = "random_future"
) -> dict:
    """The shuffled-goal loss gap of an already trained policy (the train stage's), on the
    validation windows of the project's kitchen tables, goals drawn by `goal_rule`."""
    root = Path(root)
    policy = Policy.load(policy_dir)
    tables = read_play_tables(root / f"data/02_intermediate/{DATASET}")
    c = policy.config
    data = build_training_data(tables.steps, tables.episodes, policy.bin_centers, c.window, c.goal_length, goal_rule,
                               c.obs_keep, c.goal_keep)  # fmt: skip
    own, shuffled = goal_shuffle_gap(policy.model, data.validation, policy.bin_centers)
    return {"policy": str(policy_dir), "goal_rule": goal_rule, "validation_class_loss": own,
            "validation_class_loss_shuffled_goals": shuffled, "goal_shuffle_class_loss_gap": shuffled - own}  # fmt: skip


def saved_goal_sets(root: Path) -> dict[str, GoalSet]:
    """The evaluate stage's held-out and training goal sets, as it saved them."""
    reports = root / f"data/08_reporting/{DATASET}"
    return {name: GoalSet.from_dict(json.loads((reports / f"goal_set_{name}.json").read_text()))
            for name in ("heldout", "train")}  # fmt: skip


def saved_goal_rollouts(policy: Policy, steps, episodes, goal_sets: dict[str, GoalSet], rollouts: int, threads: int,
                        seed: int) -> dict:  # fmt: skip
    """Scores and selectivity of `policy`'s rollouts on the saved goal sets (no references)."""
    config = EvaluateConfig(num_goals=len(goal_sets["heldout"]), rollouts_per_goal=rollouts,
                            max_steps=TASK.evaluation.max_steps, workers=min(2, threads), videos=0,
                            unconditional_reference=False, scripted_reference=False, seed=seed,
                            num_threads=threads)  # fmt: skip
    goals = {k: g.last_frames(policy.goal_length) for k, g in goal_sets.items()}
    metrics = evaluate_goal_conditioned(policy, TASK, steps, episodes, config, None, goal_sets=goals).metrics
    keep = ("goal_score", "goal_selectivity", "extra_tasks", "order_match_rate", "first_task_match_rate")
    return {f"{split}_{k}": metrics.get(f"{split}_{k}") for split in ("heldout", "train") for k in keep}


def saved_policy_at_temperature(policy_dir: str | Path, temperature: float, rollouts: int = 5, threads: int = 2,
                                seed: int = 0, root: str | Path = ".") -> dict:  # fmt: skip
    """The saved policy's rollouts on the saved goal sets, sampling its bins at `temperature`."""
    root = Path(root)
    torch.set_num_threads(threads)
    policy = Policy.load(policy_dir, temperature=temperature)
    tables = read_play_tables(root / f"data/02_intermediate/{DATASET}")
    return {"policy": str(policy_dir), "temperature": temperature, "rollouts_per_goal": rollouts, "seed": seed,
            **saved_goal_rollouts(policy, tables.steps, tables.episodes, saved_goal_sets(root), rollouts, threads,
                                  seed)}  # fmt: skip


def run_variant(variant: str, epochs: int | None = None, rollouts: int = 3, threads: int = 2, seed: int = 0,
                root: str | Path = ".") -> dict:  # fmt: skip
    """Train one variant and measure its conditioning; returns its figures."""
    if variant not in VARIANTS:
        raise ValueError(f"unknown variant {variant!r}; known: {sorted(VARIANTS)}")
    root = Path(root)
    torch.set_num_threads(threads)
    optimization = {"num_threads": threads, "seed": seed, **({"epochs": epochs} if epochs else {})}
    recipe = TrainStageConfig.from_params(stage_parameters(root, "train", dataset=DATASET)).recipe
    recipe = recipe.overridden(VARIANTS[variant])
    recipe = recipe.overridden({"optimization": optimization})
    tables = read_play_tables(root / f"data/02_intermediate/{DATASET}")
    steps, episodes = tables.steps, tables.episodes
    bins = ActionBins.from_dict(
        json.loads((root / f"data/06_models/{DATASET}/bins/action_bins.json").read_text())
    )
    goal_sets = saved_goal_sets(root)
    t0 = time.perf_counter()
    fitted = recipe.fit(steps, episodes, bins.centers)
    train_s = time.perf_counter() - t0
    own, shuffled = goal_shuffle_gap(fitted.policy.model, fitted.data.validation, bins.centers, seed=seed)
    final = fitted.result.history[-1]
    return {
        "variant": variant, "epochs": recipe.optimization.get("epochs"), "rollouts_per_goal": rollouts, "seed": seed,
        **saved_goal_rollouts(fitted.policy, steps, episodes, goal_sets, rollouts, threads, seed),
        "validation_class_loss": own, "validation_class_loss_shuffled_goals": shuffled,
        "goal_shuffle_class_loss_gap": shuffled - own,
        "final_train_loss": final.get("train_loss"), "final_validation_loss": final.get("validation_loss"),
        "train_s": round(train_s, 1),
    }  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--variant", choices=sorted(VARIANTS))
    parser.add_argument(
        "--policy", help="instead: the offline gap of this saved policy (e.g. data/06_models/kitchen/cbet)"
    )
    parser.add_argument(
        "--temperature",
        type=float,
        default=None,
        help="with --policy: roll the saved policy out at this sampling temperature (0: argmax)",
    )
    parser.add_argument("--epochs", type=int, default=None, help="default: the train recipe's")
    parser.add_argument("--rollouts", type=int, default=3, help="per goal, on each saved goal set")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--root", default=".", help="the project folder (conf/ and data/)")
    parser.add_argument("--out", default=f"data/08_reporting/{DATASET}/conditioning.jsonl")
    args = parser.parse_args(argv)
    if (args.variant is None) == (args.policy is None):
        parser.error("give --variant or --policy")
    if args.policy and args.temperature is not None:
        result = saved_policy_at_temperature(args.policy, args.temperature, args.rollouts, args.threads, args.seed,
                                             args.root)  # fmt: skip
        report_record(result, Path(args.root) / args.out)
        return 0
    if args.policy:
        report_record(saved_policy_gap(args.policy, args.root), Path(args.root) / args.out)
        return 0
    result = run_variant(args.variant, args.epochs, args.rollouts, args.threads, args.seed, args.root)
    report_record(result, Path(args.root) / args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
