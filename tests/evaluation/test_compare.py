"""The comparison's methods and its summary: every method of parameters_compare.yml trains
and acts through the policy interface, the interval maths, and the table rebuilt from MLflow
child runs in a real sqlite store."""

from __future__ import annotations

import math

import numpy as np
import pyarrow as pa
import pytest
import yaml

from cbet_pipeline.comparison import (
    MethodSpec,
    SeedRecord,
    comparison_id,
    comparison_key,
    log_seed_run,
    mean_ci95,
    parent_run,
    records_from_child_runs,
    reusable_records,
    summary_table,
    table_markdown,
)
from cbet_pipeline.envs.registry import dataset_description
from cbet_pipeline.evaluation.goals import build_goal_set
from cbet_pipeline.evaluation.run import EvaluateConfig, evaluate_goal_conditioned
from cbet_pipeline.models.bins import fit_action_bins
from cbet_pipeline.pipelines.compare import METHODS
from cbet_pipeline.pipelines.train.config import TrainStageConfig
from cbet_pipeline.policy import Policy
from tests.conftest import PROJECT_ROOT

BLOCKPUSH = dataset_description("blockpush")

COMPARE = yaml.safe_load((PROJECT_ROOT / "conf/base/parameters_compare.yml").read_text())["blockpush"][
    "compare"
]
RECIPE = TrainStageConfig.from_params(
    yaml.safe_load((PROJECT_ROOT / "conf/base/parameters_train.yml").read_text())["blockpush"]["train"]
).recipe


def test_every_pipeline_method_has_a_config():
    assert set(COMPARE["methods"]) == set(METHODS)


@pytest.mark.parametrize("method", METHODS)
def test_method_trains_and_acts_through_the_policy_interface(method, tiny_dataset, tmp_path):
    from cbet_pipeline.data.tables import column_to_numpy

    steps, episodes = tiny_dataset.steps, tiny_dataset.episodes
    spec = MethodSpec.from_params(method, COMPARE["methods"][method], RECIPE, COMPARE["common"]).for_dataset(
        BLOCKPUSH
    )
    recipe = spec.recipe.overridden({"optimization": {"epochs": 1, "validation_batches": 1}})
    if method == "cibc":  # the optimiser's wiring, not its search: a few candidates
        recipe = recipe.overridden({"model": {"inference_samples": 64, "counter_examples": 16}})
    bins = fit_action_bins(column_to_numpy(steps, "action"), k=8, seed=0)
    fitted = recipe.fit(steps, episodes, bins.centers, seed=0)
    history = fitted.result.history
    assert len(history) == 1 and math.isfinite(history[0]["train_loss"])
    policy = fitted.policy
    expected = {"cbet": ("cbet", "goal"), "cbet_unimodal": ("cbet", "goal"), "bet": ("cbet", "none"),
                "gcbc": ("gcbc", "goal"), "cbet_labels": ("cbet", "label"), "wgcsl": ("wgcsl", "goal"),
                "gofar": ("gofar", "goal"), "cibc": ("ibc", "goal"), "gti": ("gti", "goal"),
                "ril": ("relay", "goal"), "play_lmp": ("play_lmp", "goal")}[method]  # fmt: skip
    assert (policy.architecture, policy.conditioning) == expected

    goal_set = build_goal_set(steps, episodes, BLOCKPUSH, "validation", 2, goal_length=3).last_frames(
        policy.goal_length
    )
    obs = goal_set.initial_state
    labels = np.eye(4, dtype=np.float32)[[0, 1]] if policy.conditioning == "label" else None
    policy.seed(0)
    policy.reset(2)
    actions = policy.act_batch(obs, goal_set.states, labels)
    assert actions.shape == (2, 2) and np.isfinite(actions).all()
    loaded = Policy.load(policy.save(tmp_path / method), seed=0)
    loaded.reset(2)
    policy.seed(0)
    policy.reset(2)
    np.testing.assert_array_equal(
        loaded.act_batch(obs, goal_set.states, labels), policy.act_batch(obs, goal_set.states, labels)
    )
    if policy.conditioning == "label":
        with pytest.raises(ValueError, match="label-conditioned"):
            policy.act_batch(obs, goal_set.states)
    # and through the evaluation, on saved goal sets, labels handed over by the evaluation itself
    config = EvaluateConfig(
        rollouts_per_goal=1, max_steps=4, workers=1, videos=0, unconditional_reference=False
    )
    report = evaluate_goal_conditioned(policy, BLOCKPUSH, steps, episodes, config,
                                       goal_sets={"heldout": goal_set, "train": goal_set})  # fmt: skip
    assert 0.0 <= report.metrics["heldout_goal_score"] <= 1.0


def test_continuous_head_is_deterministic_and_bins_sample():
    import torch

    from cbet_pipeline.models.cbet import CBeT, CBeTConfig

    torch.manual_seed(0)
    obs, goal = torch.randn(3, 2, 5), torch.randn(3, 1, 5)
    centers = torch.randn(4, 2)
    uni = CBeT(CBeTConfig(obs_dim=5, action_dim=2, window=2, goal_length=1, n_layer=1, n_head=1, n_embd=8,
                          action_head="continuous")).eval()  # fmt: skip
    assert uni.head.out_features == 2
    torch.testing.assert_close(uni.act(obs, goal, None, centers), uni.act(obs, goal, None, centers))
    with pytest.raises(ValueError, match="action_head"):
        CBeTConfig(obs_dim=5, action_dim=2, action_head="gaussian")


def test_ci95_on_a_known_example():
    mean, low, high = mean_ci95([0.8, 0.9, 1.0])
    half = 4.302652729911275 * 0.1 / math.sqrt(3)  # t(0.975, df=2) * s / sqrt(n)
    assert mean == pytest.approx(0.9)
    assert low == pytest.approx(0.9 - half) and high == pytest.approx(0.9 + half)
    assert math.isnan(mean_ci95([0.5])[1])  # one seed: no interval
    assert mean_ci95([0.5, float("nan"), 0.7])[0] == pytest.approx(0.6)  # NaN (no mode reached) left out


def test_table_is_rebuilt_from_the_child_runs(tmp_path):
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=f"sqlite:///{tmp_path / 'mlflow.db'}")
    experiment = client.create_experiment("compare-test", artifact_location=str(tmp_path / "artifacts"))
    parent = parent_run(client, experiment, "abc123")
    assert parent_run(client, experiment, "abc123") == parent  # found again, not duplicated
    spec = MethodSpec.from_params("cbet", COMPARE["methods"]["cbet"], RECIPE, COMPARE["common"])
    other = MethodSpec.from_params("gcbc", COMPARE["methods"]["gcbc"], RECIPE, COMPARE["common"])
    scores = {
        ("cbet", 0): 0.8,
        ("cbet", 1): 0.9,
        ("cbet", 2): 1.0,
        ("gcbc", 0): 0.2,
        ("gcbc", 1): 0.4,
        ("gcbc", 2): 0.3,
    }
    # superseded
    log_seed_run(client, experiment, parent, spec, SeedRecord("cbet", 1, {"heldout_goal_score": 0.1}))
    for (method, seed), score in scores.items():
        record = SeedRecord(method, seed, {"heldout_goal_score": score, "train_goal_score": score + 0.05,
                                           "heldout_mode_entropy": 1.5})  # fmt: skip
        log_seed_run(client, experiment, parent, spec if method == "cbet" else other, record)
    records = records_from_child_runs(client, experiment, parent)
    assert len(records) == 6
    table = summary_table(records, ["cbet", "gcbc"]).set_index("method")
    assert table.loc["cbet", "heldout_goal_score"] == pytest.approx(0.9)
    assert table.loc["gcbc", "heldout_goal_score"] == pytest.approx(0.3)
    assert table.loc["cbet", "ci95_high"] == pytest.approx(mean_ci95([0.8, 0.9, 1.0])[2])
    assert table.loc["gcbc", "train_goal_score"] == pytest.approx(0.35)
    child = client.search_runs([experiment], filter_string=f"tags.`mlflow.parentRunId` = '{parent}'")[0]
    assert child.data.params["method"] in ("cbet", "gcbc") and "optimization.epochs" in child.data.params
    markdown = table_markdown(summary_table(records, ["cbet", "gcbc"], {"cbet": 0.90, "gcbc": None}))
    assert "| cbet | 3 | 0.900 |" in markdown
    assert markdown.splitlines()[2].endswith("| 0.90 |") and markdown.splitlines()[3].endswith("| n/a |")


def test_a_resumed_comparison_reuses_only_seeds_run_with_the_same_settings(tmp_path):
    from mlflow.tracking import MlflowClient

    assert comparison_id(
        {"seeds": [0, 1, 2], "parallel_seeds": 3, "num_goals": 6},
        "data",
        {},
        # more seeds: the same comparison
    ) == comparison_id({"seeds": [0, 1, 2, 3, 4], "parallel_seeds": 2, "num_goals": 6}, "data", {})
    assert comparison_id({"num_goals": 6}, "data", {}) != comparison_id({"num_goals": 7}, "data", {})
    episodes = pa.table({"episode_name": ["a", "b"]})
    centers = np.zeros((4, 2))
    assert comparison_key(episodes, {}, {}, centers) == comparison_key(
        episodes, {}, {"seeds": [0, 1]}, centers
    )
    # other bins
    assert comparison_key(episodes, {}, {}, centers) != comparison_key(episodes, {}, {}, centers + 0.1)
    client = MlflowClient(tracking_uri=f"sqlite:///{tmp_path / 'mlflow.db'}")
    experiment = client.create_experiment("resume-test", artifact_location=str(tmp_path / "artifacts"))
    parent = parent_run(client, experiment, "abc123")
    spec = MethodSpec.from_params("cbet", COMPARE["methods"]["cbet"], RECIPE, COMPARE["common"])
    warmer = MethodSpec.from_params(
        "cbet", {**COMPARE["methods"]["cbet"], "temperature": 0.5}, RECIPE, COMPARE["common"]
    )
    policy = tmp_path / "policy0"
    policy.mkdir()
    (policy / "config.json").write_text("{}")
    run0 = log_seed_run(
        client, experiment, parent, spec, SeedRecord("cbet", 0, {"heldout_goal_score": 0.7}, str(policy))
    )
    log_seed_run(client, experiment, parent, spec, SeedRecord("cbet", 1, {"heldout_goal_score": 0.8}))
    # latest
    log_seed_run(client, experiment, parent, warmer, SeedRecord("cbet", 1, {"heldout_goal_score": 0.9}))
    dirs = {s: tmp_path / "out" / f"seed{s}" for s in (0, 1, 2)}
    found = reusable_records(client, experiment, parent, spec, [0, 1, 2], dirs)
    assert sorted(found) == [0]  # seed 1's latest run is another temperature; seed 2 never ran
    run_id, record = found[0]
    assert run_id == run0 and record.metrics == {"heldout_goal_score": 0.7}
    # the policy is back where the stage writes it
    assert (dirs[0] / "policy" / "config.json").read_text() == "{}"
    assert sorted(reusable_records(client, experiment, parent, warmer, [0, 1], dirs)) == [1]
