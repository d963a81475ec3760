"""The project run the way a user runs it: `dvc repro`, the MLflow registry, the studies and the
notebook, in a fresh copy of the project, on the tiny configuration. The tests share one copy
of the session's tiny project and run in file order, on one xdist worker; the tests that run
commands which change the project (`kedro run`, `dvc exp run`) are in test_project_commands.py,
each on a copy of its own."""

import importlib
import json
import os
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import torch
import yaml

from cbet_pipeline.data import column_to_numpy, read_table
from cbet_pipeline.data.tables import read_mapped_table
from cbet_pipeline.encoders.features import FeatureMaps
from cbet_pipeline.policy import VisualPolicy
from tests.conftest import mlflow_tracking_uri
from tests.integration.project import BLOCKPUSH_STAGES, copy_project, run_in

pytestmark = [pytest.mark.integration, pytest.mark.xdist_group("tiny_project_checks")]


@pytest.fixture(scope="module")
def project(tiny_project: Path, tmp_path_factory) -> Path:
    return copy_project(tiny_project, tmp_path_factory.mktemp("checks") / "cbet-pipeline")


@pytest.fixture
def study(project, capsys):
    """`python -m studies.<name> --root <project> ...` called in this process (no
    new interpreter to start): returns its stdout. What a study sets for its process (torch's
    threads, MLflow's tracking URI) is put back afterwards."""

    def run(name: str, *args: str) -> str:
        module = importlib.import_module(f"studies.{name}")
        threads = torch.get_num_threads()
        capsys.readouterr()
        try:
            with mlflow_tracking_uri(f"sqlite:///{project / 'mlflow.db'}"):
                assert module.main(["--root", str(project), *args]) in (0, None)
        finally:
            torch.set_num_threads(threads)
        return capsys.readouterr().out

    return run


def test_dvc_repro_runs_the_whole_chain(project):
    raw = sorted((project / "data/01_raw/blockpush").iterdir())
    assert [p.name for p in raw] == [f"episode_{i:06d}" for i in range(6)]
    steps = read_table(project / "data/02_intermediate/blockpush/steps.parquet")
    episodes = read_table(project / "data/02_intermediate/blockpush/episodes.parquet")
    assert episodes.num_rows == 6
    assert steps.num_rows == sum(episodes.column("length").to_pylist())
    state = column_to_numpy(steps, "state")
    assert state.shape[1] == 16 and np.isfinite(state).all()
    assert {"overhead_video", "front_video"} <= set(steps.column_names)
    assert (project / "data/08_reporting/blockpush/play_data.png").stat().st_size > 10_000
    assert (project / "dvc.lock").is_file()
    lock = yaml.safe_load((project / "dvc.lock").read_text())["stages"]
    for stage in ("collect", "ingest", "bins", "train", "evaluate", "encode", "train_visual", "evaluate_visual",
                  "compare_goals", "compare_summary"):  # fmt: skip
        assert f"{stage}@blockpush" in lock  # one matrix stage per dataset
    assert {f"compare_method@blockpush-{m}" for m in ("cbet", "gcbc")} <= set(lock)
    assert (project / "data/06_models/blockpush/bins/action_bins.json").is_file()
    assert (project / "data/06_models/blockpush/cbet/config.json").is_file()
    assert (project / "data/06_models/blockpush/checkpoints/cbet_last.pt").is_file()
    metrics = json.loads((project / "data/08_reporting/blockpush/evaluation_metrics.json").read_text())
    for key in ("heldout_goal_score", "heldout_goal_fraction", "train_goal_score", "unconditional_goal_score",
                "env_steps_per_s"):  # fmt: skip
        assert key in metrics
    assert 0.0 <= metrics["heldout_goal_score"] <= 1.0
    assert metrics["heldout_goal_fraction"] == metrics["heldout_goal_score"]  # block push scores out of 1
    goals = json.loads((project / "data/08_reporting/blockpush/goal_set_heldout.json").read_text())
    assert goals["split"] == "validation" and len(goals["goals"]) == 2
    assert all("seed" in g and "episode_name" in g for g in goals["goals"])
    assert list((project / "data/08_reporting/blockpush/videos/heldout").glob("*.mp4"))


def test_second_dvc_repro_does_nothing(project):
    before = (project / "data/02_intermediate/blockpush/steps.parquet").stat().st_mtime_ns
    out = run_in(["dvc", "repro", *BLOCKPUSH_STAGES], project).stdout
    assert "didn't change, skipping" in out and "Running stage" not in out
    assert (project / "data/02_intermediate/blockpush/steps.parquet").stat().st_mtime_ns == before
    status = run_in(["dvc", "status", *BLOCKPUSH_STAGES], project).stdout
    assert "up to date" in status


def test_mlflow_has_a_run_per_stage_with_params_and_metrics(project):
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=f"sqlite:///{project / 'mlflow.db'}")
    experiment = client.get_experiment_by_name("cbet_pipeline")
    runs = {r.info.run_name: r for r in client.search_runs([experiment.experiment_id])}
    assert {"collect", "ingest", "bins", "train", "evaluate"} <= set(runs)
    assert {r.data.tags["cbet.dataset"] for r in runs.values() if "cbet.pid" in r.data.tags} == {"blockpush"}
    collect = runs["collect"].data
    assert collect.params["blockpush.collect.num_episodes"] == "6"
    assert collect.metrics["collect.episodes"] == 6
    assert collect.metrics["collect.steps_per_s"] > 0
    assert {f"collect.mode{i}_success" for i in range(4)} <= set(collect.metrics)
    ingest = runs["ingest"].data
    assert ingest.params["blockpush.ingest.validation_fraction"] == "0.34"  # the tiny environment's value
    assert ingest.metrics["ingest.frames"] > 0 and ingest.metrics["ingest.frames_per_s"] > 0
    artifacts = [a.path for a in client.list_artifacts(runs["ingest"].info.run_id)]
    assert "play_data.png" in artifacts
    train = runs["train"]
    history = client.get_metric_history(train.info.run_id, "train.train_loss")
    assert [m.step for m in history] == [0, 1]  # one point per epoch
    assert "train.validation_class_loss" in train.data.metrics
    assert train.data.params["blockpush.train.model.n_embd"] == "72"
    # the runs table's Dataset column: what train read, at the DVC version dvc.lock records
    inputs = {d.dataset.name: d.dataset for d in train.inputs.dataset_inputs}
    assert {"blockpush.play_tables", "blockpush.action_bins"} <= set(inputs)
    lock = yaml.safe_load((project / "dvc.lock").read_text())["stages"]
    tables_md5 = next(
        o["md5"] for o in lock["ingest@blockpush"]["outs"] if o["path"] == "data/02_intermediate/blockpush"
    )
    assert train.data.tags["cbet.data_version.blockpush.play_tables"] == tables_md5
    assert inputs["blockpush.play_tables"].digest == tables_md5.removesuffix(".dir")
    version = client.get_model_version("cbet-blockpush-tiny", "1")
    assert version.run_id == train.info.run_id
    evaluate = runs["evaluate"].data.metrics
    assert "heldout_goal_score" in evaluate and "train_goal_score" in evaluate
    eval_artifacts = {a.path for a in client.list_artifacts(runs["evaluate"].info.run_id)}
    assert {"videos", "evaluation_trajectories.png", "goal_set_heldout.json"} <= eval_artifacts


def test_policy_loads_from_the_mlflow_registry(project):
    import numpy as np

    from cbet_pipeline.policy import Policy

    with mlflow_tracking_uri(f"sqlite:///{project / 'mlflow.db'}"):
        policy = Policy.load("models:/cbet-blockpush-tiny/1", seed=0)
    local = Policy.load(project / "data/06_models/blockpush/cbet", seed=0)
    obs = np.zeros((2, 16), np.float32)
    policy.reset(2)
    local.reset(2)
    np.testing.assert_array_equal(policy.act_batch(obs, obs), local.act_batch(obs, obs))


def test_visual_chain_writes_features_a_visual_policy_and_the_same_metrics(project):
    from mlflow.tracking import MlflowClient

    from cbet_pipeline.policy import VisualPolicy

    steps = read_table(project / "data/02_intermediate/blockpush/steps.parquet")
    features = read_mapped_table(project / "data/04_feature/blockpush/step_features.arrow")
    assert features.num_rows == steps.num_rows
    assert column_to_numpy(features, "front_embedding").shape == (steps.num_rows, 512)
    from cbet_pipeline.encoders.features import FeatureMaps

    maps = FeatureMaps.load(project / "data/04_feature/blockpush/feature_maps")
    maps.check_rows(steps)
    assert maps.stage == "layer4" and maps.shape("overhead") == (512, 2, 2)  # 48 px frames
    reports = project / "data/08_reporting/blockpush"
    encode = json.loads((reports / "visual/encode_metrics.json").read_text())
    for key in ("overhead.byol_images_per_s", "embed_images_per_s", "diagnostic.all_cameras.nn_agreement",
                "diagnostic.all_cameras.random_agreement"):  # fmt: skip
        assert key in encode
    state_metrics = json.loads((reports / "evaluation_metrics.json").read_text())
    visual_metrics = json.loads((reports / "visual/evaluation_metrics.json").read_text())
    # the same names, so they compare directly, beside the state policy's goals by outcome (states,
    # which no camera frame shows)
    by_outcome = {k for k in state_metrics if k.startswith(("outcome_", "playable_"))}
    assert by_outcome and set(visual_metrics) == set(state_metrics) - by_outcome
    assert 0.0 <= state_metrics["outcome_goal_score"] <= 1.0
    assert list((reports / "visual/videos/heldout").glob("*.mp4"))
    assert (reports / "visual/representation_diagnostic.png").stat().st_size > 10_000

    client = MlflowClient(tracking_uri=f"sqlite:///{project / 'mlflow.db'}")
    experiment = client.get_experiment_by_name("cbet_pipeline")
    runs = {r.info.run_name: r for r in client.search_runs([experiment.experiment_id])}
    assert {"encode", "train_visual", "evaluate_visual"} <= set(runs)
    losses = client.get_metric_history(runs["encode"].info.run_id, "overhead.byol_loss")
    assert [m.step for m in losses] == [1, 2, 3]  # tiny: 3 BYOL steps, logged every step
    assert "encode.diagnostic.overhead.nn_agreement" in runs["encode"].data.metrics
    assert "byol_loss.png" in {a.path for a in client.list_artifacts(runs["encode"].info.run_id)}
    assert "heldout_goal_score" in runs["evaluate_visual"].data.metrics

    with mlflow_tracking_uri(f"sqlite:///{project / 'mlflow.db'}"):
        policy = VisualPolicy.load("models:/cbet-blockpush-visual-tiny/1", seed=0)
    assert policy.reads_maps and policy.cameras == ("overhead", "front")
    assert policy.obs_dim == 2 * 2 * 4 + 16  # two cameras x 4 keypoints x (x, y) + proprio
    images = {c: np.zeros((1, 48, 48, 3), np.uint8) for c in policy.cameras}
    policy.reset(1)
    action = policy.act_batch(
        np.zeros((1, 16), np.float32), np.zeros((1, 3, policy.obs_dim), np.float32), images=images
    )
    assert action.shape == (1, 2) and np.isfinite(action).all()


def test_block_precision_study_runs_on_the_encoded_project(project, study):
    """The study behind the visual chain's diagnosis: block xy read out of the embeddings."""
    out = "data/08_reporting/blockpush/visual/block_precision.jsonl"
    stdout = study("block_precision", "--mode", "readout", "--epochs", "1", "--goals", "2", "--threads", "1")
    result = json.loads(stdout.strip().splitlines()[-1])
    assert result["mode"] == "readout" and 0 < result["readout_block_xy_mae_m"] < 1
    assert 0 <= result["heldout_goal_score"] <= 1 and 0 <= result["train_goal_score"] <= 1
    assert json.loads((project / out).read_text().splitlines()[-1]) == result


def test_augmentation_readout_study_runs_on_the_project(study):
    stdout = study("augmentation_readout", "--presets", "none", "shift", "--steps", "2", "--max-frames", "32",
                   "--threads", "1")  # fmt: skip
    results = [json.loads(line) for line in stdout.strip().splitlines()[-2:]]
    assert [r["preset"] for r in results] == ["none", "shift"] and results[0]["byol_steps"] == 0
    assert all(0 < r["readout_block_xy_mae_mm"] < 1000 and r["held_out_frames"] > 0 for r in results)


def test_spatial_readout_and_goal_seed_studies_run_on_the_project(project, study, tmp_path):
    stdout = study("spatial_readout", "--encoder", str(project / "data/06_models/blockpush/visual_encoder"),
                   "--cameras", "overhead", "--stages", "layer4", "pooled", "--steps", "3", "--autoencoder-steps", "3",
                   "--threads", "1")  # fmt: skip
    results = [json.loads(line) for line in stdout.strip().splitlines() if line.startswith("{")]
    assert [(r["stage"], r["readout"]) for r in results] == [
        ("layer4", "ridge"),
        ("layer4", "keypoints"),
        ("layer4", "autoencoder"),
        ("pooled", "ridge"),
    ]
    assert all(0 < r["block_xy_mae_mm"] < 1000 for r in results)
    stdout = study(
        "visual_goal_seeds", "--env", "tiny", "--goal-seeds", "1", "--rollouts", str(tmp_path / "r.csv")
    )
    result = json.loads(stdout.strip().splitlines()[-1])
    assert (
        result["goal_seed"] == 1 and 0 <= result["heldout_goal_score"] <= 1 and result["heldout_goals"] >= 1
    )
    rollouts = pd.read_csv(tmp_path / "r_seed1.csv")  # one row per rollout, its score and steps
    assert len(rollouts) == result["heldout_goals"] * result["rollouts_per_goal"]
    assert (
        rollouts["score"].mean() == pytest.approx(result["heldout_goal_score"])
        and (rollouts["steps"] > 0).all()
    )


def test_layer4_finetune_study_trains_through_layer4_and_logs_its_run(project, study, tmp_path):
    """Item 4 on the tiny project: layer3 maps cached, layer4 fine-tuned from the tiny keypoint
    policy, the reloaded policy scored, one MLflow run with the study's tag."""
    from mlflow.tracking import MlflowClient

    stdout = study("layer4_finetune", "--env", "tiny", "--out", str(tmp_path), "--warm-start",
                   str(project / "data/06_models/blockpush/visual_cbet"), "--epochs", "1", "--skip-warm-evaluation",
                   "--goal-seeds", "1")  # fmt: skip
    result = json.loads(stdout.strip().splitlines()[-1])
    assert result["variant"] == "layer4_finetuned" and 0 <= result["heldout_goal_score"] <= 1
    assert result["s_per_step"] > 0 and 0 < result["keypoints.all_cameras.probe_block_xy_mae_m"] < 1
    assert FeatureMaps.load(tmp_path / "layer3_maps").shape("overhead")[0] == 256
    reloaded = VisualPolicy.load(tmp_path / "finetuned_policy")
    assert (
        reloaded.policy.model.config.trainable_stage == "layer4"
        and reloaded.encoder.config.map_stage == "layer3"
    )
    client = MlflowClient(tracking_uri=f"sqlite:///{project / 'mlflow.db'}")
    experiment = client.get_experiment_by_name("cbet_pipeline").experiment_id
    runs = client.search_runs([experiment], filter_string="tags.`cbet.study` = 'layer4_finetune'")
    assert [r.info.run_name for r in runs] == ["layer4_finetune.layer4_finetuned"]
    assert runs[0].data.metrics["heldout_goal_score"] == pytest.approx(result["heldout_goal_score"])


def test_compare_table_is_rebuilt_from_the_mlflow_child_runs(project):
    import pandas as pd
    from mlflow.tracking import MlflowClient

    from cbet_pipeline.pipelines.compare import METHODS

    reports = project / "data/08_reporting/blockpush/compare"
    table = pd.read_csv(reports / "comparison.csv")
    assert table["method"].tolist() == list(METHODS)
    assert (table["seeds"] == 1).all()  # the tiny comparison: one seed
    assert "| cbet |" in (reports / "comparison.md").read_text()
    assert (reports / "comparison.png").stat().st_size > 10_000
    summary = json.loads((reports / "compare_metrics.json").read_text())

    client = MlflowClient(tracking_uri=f"sqlite:///{project / 'mlflow.db'}")
    experiment = client.get_experiment_by_name("cbet_pipeline")
    # the UI opens on the runs table, and each kedro run names the commit of its code
    assert experiment.tags["mlflow.experimentKind"] == "custom_model_development"
    commit = run_in(["git", "rev-parse", "HEAD"], project).stdout.strip()
    kedro_runs = client.search_runs([experiment.experiment_id], filter_string="tags.`cbet.pid` != ''")
    assert kedro_runs and all(r.data.tags["cbet.git_commit"].startswith(commit) for r in kedro_runs)
    experiment = experiment.experiment_id
    parent = summary["parent_run_id"]
    assert "cbet.comparison" in client.get_run(parent).data.tags
    children = client.search_runs([experiment], filter_string=f"tags.`mlflow.parentRunId` = '{parent}'")
    assert sorted((c.data.tags["cbet.method"], c.data.tags["cbet.seed"]) for c in children) == sorted(
        (m, "0") for m in METHODS
    )
    curves = {c.data.tags["cbet.method"]: c.info.run_id for c in children}
    for method, statistic in (("cbet", "train_loss"), ("wgcsl", "train_weight_mean"), ("gofar", "train_weight_nonzero"),
                              ("cibc", "train_info_nce"), ("gti", "train_kl"),
                              ("ril", "train_subgoal_nll")):  # fmt: skip
        assert [m.step for m in client.get_metric_history(curves[method], statistic)] == [0]  # one tiny epoch
    for method in METHODS:
        mine = [
            c.data.metrics["heldout_goal_score"] for c in children if c.data.tags["cbet.method"] == method
        ]
        row = table.set_index("method").loc[method]
        assert row["heldout_goal_score"] == pytest.approx(np.mean(mine))
        assert client.get_run(parent).data.metrics[f"{method}.heldout_goal_score"] == pytest.approx(
            np.mean(mine)
        )
    first = next(
        c for c in children if c.data.tags["cbet.method"] == "gcbc" and c.data.tags["cbet.seed"] == "0"
    )
    assert [a.path for a in client.list_artifacts(first.info.run_id, "videos/heldout")]
    assert {"policy", "videos"} <= {a.path for a in client.list_artifacts(first.info.run_id)}


def test_comparison_notebook_runs_headless(project):
    import nbformat
    from nbclient import NotebookClient

    from cbet_pipeline.pipelines.compare import METHODS

    notebook = nbformat.read(project / "notebooks/compare_methods.ipynb", as_version=4)
    os.environ["CBET_PROJECT_ROOT"] = str(project)
    try:
        NotebookClient(notebook, timeout=300, kernel_name="python3",
                       resources={"metadata": {"path": str(project / "notebooks")}}).execute()  # fmt: skip
    finally:
        del os.environ["CBET_PROJECT_ROOT"]
    outputs = [o for cell in notebook.cells if cell.cell_type == "code" for o in cell.get("outputs", [])]
    text = "\n".join(o.get("text", "") for o in outputs if o.get("output_type") == "stream")
    assert f"{len(METHODS)} child runs" in text  # the tiny comparison: every method, one seed
    videos = [o for o in outputs if "<video" in o.get("data", {}).get("text/html", "")]
    assert len(videos) == len(METHODS)  # one per method
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert images  # the chart
