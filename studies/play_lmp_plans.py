"""Which of Play-LMP's pieces fails when its toy score is low: the recurrent policy's action
error on validation windows, step by step from the window's start, with the plan taken from
the recogniser q (what training saw), the proposer p (what a rollout sees: its mean or a
sample) or no plan (z = 0), and with the goal removed.

    python -m studies.play_lmp_plans --epochs 20 --optimization '{"lr": 1e-3}'   # the others' toy schedule
    python -m studies.play_lmp_plans --epochs 100 --optimization '{"lr": 1e-3}'
    python -m studies.play_lmp_plans                                            # the test's recipe

If q's plan acts well and p's does not, the proposer is what fails; if neither acts well on the
window's first steps, the policy is unfit. Data and recipe are `studies.toy_reacher`'s; prints
one JSON line: the mean error (inside the episode) and its value at each window step.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

from cbet_pipeline.models.mixture import mixture_choice
from cbet_pipeline.models.plans import gaussian_sample
from cbet_pipeline.models.training_data import build_training_data
from studies.records import RecordLines
from studies.toy_reacher import add_recipe_arguments, toy_play_tables, toy_recipe
from tests.toy_dataset import TOY


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    add_recipe_arguments(parser)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=None, help="also write the JSON line here")
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    tables = toy_play_tables()
    recipe = toy_recipe("play_lmp", args)
    fitted = recipe.fit(
        tables.steps, tables.episodes, np.zeros((1, TOY.action_dim), np.float32), seed=args.seed
    )
    model = fitted.policy.model.eval()
    c = model.config
    data = build_training_data(tables.steps, tables.episodes, np.zeros((1, TOY.action_dim), np.float32),
                               window=c.window, goal_length=1, goal_rule=recipe.goal_rule, obs_keep=c.obs_keep,
                               goal_keep=c.goal_keep, pad_end=True)  # fmt: skip
    sampler = data.validation
    batch = sampler.batch(torch.arange(min(len(sampler), 2000)), torch.Generator().manual_seed(0))
    obs, goal, inside = batch.obs, batch.goal[:, -1], batch.inside

    def errors(plan: torch.Tensor, goal: torch.Tensor) -> dict:
        raw = model.action_outputs(obs, goal, plan)
        actions = model.box.unnormalise(mixture_choice(raw, c.mixtures, c.action_dim, c.min_std))
        error = (actions - batch.actions).norm(dim=-1)
        per_step = (error * inside).sum(0) / inside.sum(0)
        return {
            "mean": round(error[inside].mean().item(), 4),
            "per_step": [round(e, 4) for e in per_step.tolist()],
        }

    with torch.no_grad():
        mean_q, _ = model.recognise(obs)
        mean_p, log_var_p = model.propose(obs[:, 0], goal)
        sample_p = gaussian_sample(mean_p, log_var_p, torch.Generator().manual_seed(0))
        no_goal = torch.zeros_like(goal)
        record = {
            "model": recipe.model, "optimization": recipe.optimization, "seed": args.seed,
            "action_norm": round(batch.actions[inside].norm(dim=-1).mean().item(), 4),
            "q_plan": errors(mean_q, goal), "p_plan_mean": errors(mean_p, goal), "p_plan_sample": errors(sample_p, goal),
            "no_plan": errors(torch.zeros_like(mean_q), goal),
            "p_plan_goal_removed": errors(model.propose(obs[:, 0], no_goal)[0], no_goal),
            "validation_action_error": round(fitted.result.history[-1]["validation_action_error"], 5),
        }  # fmt: skip
    lines = RecordLines()
    lines.add(record)
    lines.write(args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
