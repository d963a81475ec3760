"""A second dataset through the same stages, with no stage code written for it: the toy point
reacher of `tests.toy_dataset` (4-D state, 3-D actions, a score out of 2, random-future
goals, no modes, no cameras) is registered, given parameters, and run with Kedro through
collect -> ingest -> bins -> train -> evaluate on the project's own catalog and MLflow
store; then the same recordings as a dataset without a simulator, which gets the offline
stages only."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import minari
import mlflow
import numpy as np
import pytest
import yaml
from kedro.framework.project import pipelines
from kedro.framework.session import KedroSession
from kedro.framework.startup import bootstrap_project

from cbet_pipeline import report
from cbet_pipeline.data import column_to_numpy, read_table
from cbet_pipeline.envs.registry import DATASETS, register_dataset
from cbet_pipeline.models.bins import ActionBins
from cbet_pipeline.pipeline_registry import stage_pipeline
from cbet_pipeline.policy import Policy, VisualPolicy, load_policy
from cbet_pipeline.recording import read_episode
from cbet_pipeline.recording.video import check_video
from studies import embedding_probe
from tests.conftest import PROJECT_ROOT, mlflow_tracking_uri
from tests.kitchen_minari import write_franka_kitchen_minari
from tests.toy_dataset import TOY, TOY_OFFLINE, toy_parameters

pytestmark = pytest.mark.integration


@pytest.fixture
def toy_project(tmp_path, monkeypatch):
    """The project's configuration in a fresh folder (data and mlflow.db land there), with the
    toy datasets registered for the duration of the test."""
    root = tmp_path / "project"
    shutil.copytree(PROJECT_ROOT / "conf", root / "conf")
    shutil.copy2(PROJECT_ROOT / "pyproject.toml", root / "pyproject.toml")
    (root / "src").mkdir()  # Kedro wants a source folder; the package is the installed one
    monkeypatch.chdir(root)
    bootstrap_project(root)
    for description in (TOY, TOY_OFFLINE):
        register_dataset(description)
    pipelines.configure("cbet_pipeline.pipeline_registry")  # rebuilt with the toy namespaces
    with mlflow_tracking_uri(f"sqlite:///{root / 'mlflow.db'}"):
        yield root
        while mlflow.active_run() is not None:  # kedro-mlflow's runs are this process's: leave none behind
            mlflow.end_run()
    for description in (TOY, TOY_OFFLINE):
        DATASETS.pop(description.name, None)
    pipelines.configure("cbet_pipeline.pipeline_registry")


def _run(root: Path, name: str, stages: list[str], params: dict | None = None) -> None:
    params = toy_parameters(name) if params is None else params
    with KedroSession.create(
        project_path=root, env="tiny", runtime_params={name: params} if params else {}
    ) as session:
        session.run(pipeline_names=stages, namespaces=[name])
    while mlflow.active_run() is not None:  # the next run logs its own parameters, not into this one
        mlflow.end_run()


def test_toy_dataset_runs_the_tiny_chain_through_the_same_stages(toy_project):
    from mlflow.tracking import MlflowClient

    root = toy_project
    _run(root, "toy", ["collect", "ingest", "bins", "train", "evaluate"])

    assert len(list((root / "data/01_raw/toy").glob("episode_*"))) == 8
    steps = read_table(root / "data/02_intermediate/toy/steps.parquet")
    assert column_to_numpy(steps, "state").shape[1] == 4 and column_to_numpy(steps, "action").shape[1] == 3
    assert not [c for c in steps.column_names if c.endswith("_video")]  # no cameras
    bins = ActionBins.load(root / "data/06_models/toy/bins/action_bins.json")
    assert bins.centers.shape == (8, 3)
    policy = Policy.load(root / "data/06_models/toy/cbet")
    assert (policy.model.config.obs_dim, policy.model.config.action_dim) == (4, 3)

    metrics = json.loads((root / "data/08_reporting/toy/evaluation_metrics.json").read_text())
    assert 0.0 <= metrics["heldout_goal_score"] <= 2.0  # the toy's own score, out of 2
    assert metrics["heldout_goal_fraction"] == pytest.approx(metrics["heldout_goal_score"] / 2)
    mode_metrics = [k for k in metrics if "_mode_" in k or k.endswith("_no_mode_rate")]
    assert "heldout_mode_match_rate" in mode_metrics  # the same names as block push's ...
    assert all(metrics[k] is None for k in mode_metrics)  # ... undefined without play modes
    goals = json.loads((root / "data/08_reporting/toy/goal_set_heldout.json").read_text())
    assert all(len(g["outcome"]) == 2 and g["outcome"][0] >= 0 for g in goals["goals"])  # a corner reached
    assert list((root / "data/08_reporting/toy/videos/heldout").glob("*.mp4"))

    client = MlflowClient()
    experiment = client.get_experiment_by_name("cbet_pipeline")
    (run,) = client.search_runs([experiment.experiment_id])
    assert run.data.tags["cbet.dataset"] == "toy"
    assert run.data.metrics["heldout_goal_fraction"] == pytest.approx(metrics["heldout_goal_fraction"])
    assert run.data.params["toy.train.goal_rule"] == "random_future"
    assert not (root / "data/01_raw/blockpush").exists()  # the namespace kept block push out

    # the same recordings, as a dataset without a simulator: ingest, bins and train only
    shutil.copytree(root / "data/01_raw/toy", root / "data/01_raw/toy_offline")
    for stage in ("collect", "evaluate", "compare_goals", "evaluate_visual", "encode"):
        assert not stage_pipeline(stage, {TOY_OFFLINE.name: TOY_OFFLINE}).nodes
    _run(root, "toy_offline", ["ingest", "bins", "train"])
    train = json.loads((root / "data/08_reporting/toy_offline/train_metrics.json").read_text())
    assert np.isfinite(train["validation_loss"]) and np.isfinite(train["validation_action_error"])
    assert not (root / "data/08_reporting/toy_offline/evaluation_metrics.json").exists()


def test_kitchen_runs_the_tiny_chain_and_the_label_baseline(toy_project):
    """The kitchen (registered like block push) through the same stages, on its own tiny parameters:
    89-D recorded states, 30-D policy input, goals on the objects' 21 joints, scores out of 4 with its own task metrics, and the
    label baseline conditioned on the goal's completed tasks (7-D multi-hot); then the same play
    imported from a Minari dataset."""
    root = toy_project
    _run(root, "kitchen", ["collect", "ingest", "export", "bins", "train", "evaluate", "compare_goals",
                           "compare_cbet_labels"], params={})  # fmt: skip
    episodes = read_table(root / "data/02_intermediate/kitchen/episodes.parquet")
    assert "validation" in episodes.column("split").to_pylist()  # the held-out combination's episodes
    assert all(len(t) == 4 for t in episodes.column("tasks_completed").to_pylist())
    policy = Policy.load(root / "data/06_models/kitchen/cbet")
    assert policy.model.config.obs_dim == 89 and policy.model.config.goal_keep == list(range(9, 30))
    metrics = json.loads((root / "data/08_reporting/kitchen/evaluation_metrics.json").read_text())
    assert 0.0 <= metrics["heldout_goal_score"] <= 4.0
    assert metrics["heldout_goal_fraction"] == pytest.approx(metrics["heldout_goal_score"] / 4)
    assert {
        "heldout_kettle_rate",
        "heldout_extra_tasks",
        "train_order_match_rate",
        "scripted_goal_score",
    } <= set(metrics)
    goals = json.loads((root / "data/08_reporting/kitchen/goal_set_heldout.json").read_text())
    assert all(sum(g["outcome"]) == 4 and len(g["first_reached"]) == 7 for g in goals["goals"])
    results = json.loads((root / "data/07_model_output/kitchen/compare/cbet_labels/results.json").read_text())
    (seed,) = results["seeds"]
    assert 0.0 <= seed["metrics"]["heldout_goal_score"] <= 4.0
    # the export stage wrote the tables as Minari (minari reads it) and as a LeRobot v3 folder
    exported = minari.MinariDataset(root / "data/09_export/kitchen/minari/cbet/kitchen/play-v0/data")
    assert exported.total_episodes == episodes.num_rows == 4
    info = json.loads((root / "data/09_export/kitchen/lerobot/meta/info.json").read_text())
    assert info["codebase_version"] == "v3.0" and info["total_frames"] == sum(
        episodes.column("length").to_pylist()
    )

    # the same play as a Minari dataset in FrankaKitchen-v1's own layout (the paper's
    # D4RL/kitchen datasets), picked in the catalog: ingest -> bins -> train -> evaluate from it
    raw = [
        read_episode(d, load_frames=False) for d in sorted((root / "data/01_raw/kitchen").glob("episode_*"))
    ]
    write_franka_kitchen_minari(raw, root / "data/01_raw/kitchen_minari", "D4RL/kitchen/tiny-v2")
    source = {"type": "cbet_pipeline.datasets.foreign.MinariSourceDataset", "dataset_id": "D4RL/kitchen/tiny-v2",
              "datasets_path": "data/01_raw/kitchen_minari"}  # fmt: skip
    (root / "conf/tiny/catalog.yml").write_text(yaml.safe_dump({"kitchen.raw_recordings": source}))
    # Minari carries no splits: by name hash, episode 3 (the held-out combination's) is validation
    _run(
        root,
        "kitchen",
        ["ingest", "bins", "train", "evaluate"],
        params={"ingest": {"validation_fraction": 0.6}},
    )
    episodes = read_table(root / "data/02_intermediate/kitchen/episodes.parquet")
    assert set(episodes.column("source").to_pylist()) == {"minari:D4RL/kitchen/tiny-v2"}
    assert episodes.column("split").to_pylist() == ["train", "train", "train", "validation"]
    assert episodes.column("tasks_completed").to_pylist() == [
        e.metadata["extra"]["tasks_completed"] for e in raw
    ]
    metrics = json.loads((root / "data/08_reporting/kitchen/evaluation_metrics.json").read_text())
    assert 0.0 <= metrics["heldout_goal_score"] <= 4.0 and metrics["heldout_rollouts"] > 0


def test_fork_runs_the_visual_chain_and_its_comparison_on_camera_features(toy_project, capsys):
    """The fork road (highway-env, registered like the others) through collect -> ingest -> bins ->
    encode -> train_visual -> evaluate_visual on its tiny parameters, then one method of the
    comparison on camera features: goals of two kinds, scored per kind."""
    root = toy_project
    _run(root, "fork", ["collect", "ingest", "bins", "encode", "train_visual", "evaluate_visual",
                        "compare_visual_goals", "compare_visual_cbet"], params={})  # fmt: skip
    episodes = read_table(root / "data/02_intermediate/fork/episodes.parquet")
    assert episodes.num_rows == 6 and sorted(set(episodes.column("mode").to_pylist())) == [0, 1]
    assert "topdown_video" in read_table(root / "data/02_intermediate/fork/steps.parquet").column_names
    collect = json.loads((root / "data/08_reporting/fork/collect_metrics.json").read_text())
    assert collect["success_rate"] == 1.0
    policy = VisualPolicy.load(root / "data/06_models/fork/visual_cbet")
    assert policy.cameras == ("topdown",)
    assert policy.encoder.config.proprio_dim == 0  # camera only (the speed beside it did worse)
    metrics = json.loads((root / "data/08_reporting/fork/visual/evaluation_metrics.json").read_text())
    assert {
        "heldout_route_goal_score",
        "heldout_goal_area_goal_score",
        "unconditional_route_goal_score",
    } <= set(metrics)
    # the fork's evaluate_visual skips the training goals (train_reference)
    assert "train_goal_score" not in metrics
    goals = json.loads((root / "data/08_reporting/fork/visual/goal_set_heldout.json").read_text())
    assert [g["kind"] for g in goals["goals"]] == ["route", "route", "goal_area"]
    confusion = (root / "data/08_reporting/fork/visual/evaluation_mode_confusion.md").read_text()
    assert "route:left" in confusion and "route:right" in confusion and "goal_area" in confusion
    results = json.loads((root / "data/07_model_output/fork/compare_visual/cbet/results.json").read_text())
    (seed,) = results["seeds"]
    assert (
        results["comparison_id"].startswith("visual-") and 0.0 <= seed["metrics"]["heldout_goal_score"] <= 1.0
    )
    assert "train_goal_score" not in seed["metrics"]  # and so does its comparison
    assert isinstance(
        load_policy(root / "data/07_model_output/fork/compare_visual/cbet/runs/seed0/policy"), VisualPolicy
    )
    # what the embeddings say about the speed, from one frame and from its change over a frame
    capsys.readouterr()
    assert (
        embedding_probe.main(
            ["--root", str(root), "--dataset", "fork", "--columns", "speed", "--motion", "1"]
        )
        == 0
    )
    (probe,) = [json.loads(line) for line in capsys.readouterr().out.splitlines() if line.startswith("{")]
    assert probe["motion_lag"] == 1 and probe["validation_frames"] > 0 and probe["speed"]["mae"] > 0


def test_the_visual_kitchen_runs_the_visual_chain_from_two_cameras(toy_project, monkeypatch, capsys):
    """The paper's real-robot observation in Franka Kitchen: play of one task each, filmed from
    the two kitchen views, through collect -> ingest -> bins -> encode -> train_visual ->
    evaluate_visual; the policy reads both cameras' embeddings and the arm's angles, no object state."""
    root = toy_project
    _run(
        root,
        "kitchen_visual",
        ["collect", "ingest", "bins", "encode", "train_visual", "evaluate_visual", "evaluate_visual_scenes"],
        params={},
    )
    episodes = read_table(root / "data/02_intermediate/kitchen_visual/episodes.parquet")
    assert episodes.num_rows == 4
    steps = read_table(root / "data/02_intermediate/kitchen_visual/steps.parquet")
    assert {"front_left_video", "front_right_video"} <= set(steps.column_names)
    collect = json.loads((root / "data/08_reporting/kitchen_visual/collect_metrics.json").read_text())
    assert collect["plan_completion"] == 1.0 and collect["mean_episode_length"] < 200  # one task each
    policy = VisualPolicy.load(root / "data/06_models/kitchen_visual/visual_cbet")
    assert policy.cameras == ("front_left", "front_right")
    assert policy.encoder.config.proprio_indices == tuple(range(7))
    assert policy.encoder.config.proprio_dim == 7 * 2 * 74  # the paper's 1036
    assert policy.encoder.config.obs_dim == 2 * 512 + 1036  # 2060, as the paper
    assert episodes.column("split").to_pylist() == [
        "train",
        "train",
        "train",
        "validation",
    ]  # the held-out plan's, pinned
    metrics = json.loads(
        (root / "data/08_reporting/kitchen_visual/visual/evaluation_metrics.json").read_text()
    )
    # the paper's conditionals as goal kinds: the fresh microwave sequence held out, the play's own in training
    assert 0.0 <= metrics["heldout_microwave_door_goal_score"] <= 1.0
    assert (
        0.0 <= metrics["train_knobs_goal_score"] <= 1.0
    )  # the first kind in turn (one goal in the tiny set)
    goals = json.loads((root / "data/08_reporting/kitchen_visual/visual/goal_set_heldout.json").read_text())
    assert [g["kind"] for g in goals["goals"]] == ["microwave_door"]
    tables = (root / "data/08_reporting/kitchen_visual/visual/evaluation_mode_confusion.md").read_text()
    assert "## heldout: goal kind" in tables and "| microwave_door |" in tables  # the paper's Table 4 row
    assert "| cumulative | 0/1 | 24/50 |" in tables  # and in the paper's form, its figure beside
    monkeypatch.chdir(root)  # what `make demo DATASET=kitchen_visual` prints after the chain: the tables too
    capsys.readouterr()
    assert report.main(["--env", "tiny", "--dataset", "kitchen_visual"]) == 0
    printed = capsys.readouterr().out
    assert "the benchmark's tables" in printed and "| cumulative | 0/1 | 24/50 |" in printed
    # what the policy saw in its failure, both cameras side by side (no success in 10 steps)
    outcomes = root / "data/08_reporting/kitchen_visual/visual/videos/heldout/outcomes"
    assert sorted(p.name for p in outcomes.iterdir()) == ["microwave_door_failure_rollout_0000.mp4"]
    assert check_video(outcomes / "microwave_door_failure_rollout_0000.mp4", 11, size=(96, 48)) == 11
    # the same training goals again with two distractors in the kitchen
    scenes = json.loads(
        (root / "data/08_reporting/kitchen_visual/visual_scenes/evaluation_metrics.json").read_text()
    )
    assert 0.0 <= scenes["distractors2_knobs_goal_score"] <= 1.0 and "heldout_goal_score" not in scenes
