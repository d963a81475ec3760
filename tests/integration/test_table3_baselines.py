"""The Table 3 baselines first prove they are not broken: the ones that learn from rewards or
energies (WGCSL, GoFAR, C-IBC) and the hierarchical GTI and relay imitation, on the toy point reacher of
`tests.toy_dataset` (a unimodal task, in every method's regime), briefly trained, each reach at
least 90% of the maximum score on held-out goals, far above the same policy with its goal removed.

The toy's play dwells five steps where it arrived, so that the data shows stopping at a goal as
well as heading for one (without it every method overshoots into the walls). The recipes are
the comparison's architectures at toy sizes: C-IBC with a smaller energy and optimiser, GoFAR
at a learning rate of 3e-4 (at 1e-3 its value dual, chasing the discriminator's moving reward,
fell to 1.4 of 2 after 40 epochs; 2.0 at 3e-4), GTI with a 3-frame window and a small trunk
(its goal network as in the comparison: H = 10, KL weight 1e-4), relay imitation with windows
scaled to the toy's 12-25-step episodes (W_l = 10, W_h = 60, H = 10)."""

from __future__ import annotations

import numpy as np
import pytest

from cbet_pipeline.data.ingest import IngestConfig, ingest_recordings
from cbet_pipeline.evaluation.run import EvaluateConfig, evaluate_goal_conditioned
from cbet_pipeline.fitting import TrainingRecipe
from tests.toy_dataset import TOY, collect

pytestmark = pytest.mark.integration

OPTIMIZATION = {"epochs": 20, "batch_size": 256, "lr": 1e-3, "weight_decay": 0.0, "validation_batches": 5}
RECIPES = {
    "wgcsl": TrainingRecipe(architecture="wgcsl", goal_rule="random_future", optimization=OPTIMIZATION),
    "gofar": TrainingRecipe(
        architecture="gofar", goal_rule="episode_end", optimization={**OPTIMIZATION, "lr": 3e-4}
    ),
    "ibc": TrainingRecipe(
        architecture="ibc",
        goal_rule="random_future",
        model={"width": 64, "depth": 4, "counter_examples": 64, "inference_samples": 512},
        optimization=OPTIMIZATION,
    ),
    "relay": TrainingRecipe(
        architecture="relay",
        goal_rule="random_future",
        model={
            "window": 11,
            "high_horizon": 60,
            "replan_every": 10,
            "hidden": 128,
            "action_loss_scale": 100.0,
        },
        optimization=OPTIMIZATION,
    ),
    "gti": TrainingRecipe(
        architecture="gti",
        goal_rule="random_future",
        model={"window": 3, "n_layer": 2, "n_embd": 64, "action_loss_scale": 100.0},
        optimization=OPTIMIZATION,
    ),
    "play_lmp": TrainingRecipe(
        architecture="play_lmp",
        goal_rule="random_future",
        model={"window": 10, "hidden": 128},
        optimization={**OPTIMIZATION, "epochs": 40, "lr": 3e-3},
    ),
}
WEIGHT_STATISTICS = {"wgcsl": ("train_weight_mean", "train_advantage_threshold", "train_reward_rate"),
                     "gofar": ("train_weight_mean", "train_weight_nonzero", "train_reward_mean"),
                     "ibc": ("train_positive_ranked_first",),
                     "gti": ("train_reconstruction", "train_kl"),
                     "relay": ("train_action_loss", "train_subgoal_nll"),
                     "play_lmp": ("train_action_nll", "train_kl")}  # fmt: skip


@pytest.fixture(scope="module")
def toy_tables(tmp_path_factory):
    raw = tmp_path_factory.mktemp("toy_reacher") / "raw"
    collect(raw, {"num_episodes": 300, "max_steps": 60, "seed": 0, "dwell_steps": 5})
    tables = ingest_recordings(raw, IngestConfig(workers=1))
    return tables.steps, tables.episodes


@pytest.mark.parametrize("architecture", sorted(RECIPES))
def test_baseline_reaches_the_toy_reachers_goals(architecture, toy_tables):
    steps, episodes = toy_tables
    recipe = RECIPES[architecture].for_dataset(TOY)
    fitted = recipe.fit(steps, episodes, np.zeros((1, 3), np.float32), seed=0)
    history = fitted.result.history
    assert len(history) == recipe.optimization["epochs"]
    assert history[-1]["train_loss"] < history[0]["train_loss"]
    assert all(np.isfinite(history[-1][k]) for k in WEIGHT_STATISTICS[architecture])
    config = EvaluateConfig(num_goals=10, rollouts_per_goal=2, max_steps=40, workers=1, videos=0,
                            train_reference=False, scripted_reference=False)  # fmt: skip
    metrics = evaluate_goal_conditioned(fitted.policy, TOY, steps, episodes, config).metrics
    assert metrics["heldout_goal_score"] >= 0.9 * TOY.max_score
    assert metrics["unconditional_goal_score"] < 0.5 * TOY.max_score  # the goal is what it follows
