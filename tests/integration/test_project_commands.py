"""Commands that change the project, run the way a user runs them on the tiny configuration:
`kedro run` (again from scratch, data-parallel, with a nonsense parameter, on a damaged
episode), `dvc exp run` and an import source in dvc.yaml. Each test works on a copy of its own
of the session's tiny project, so they can run on any xdist worker, in any order."""

import json
import shutil
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from cbet_pipeline.data import read_table
from tests.conftest import files_under
from tests.integration.project import BLOCKPUSH_STAGES, run_in

pytestmark = pytest.mark.integration


@pytest.fixture
def project(project_copy: Path) -> Path:
    return project_copy


def test_training_again_from_scratch_gives_the_same_policy_bits(project):
    policy_dir = project / "data/06_models/blockpush/cbet"
    reports = project / "data/08_reporting/blockpush"
    policy = {p.name: p.read_bytes() for p in policy_dir.iterdir()}
    history = (reports / "train_history.json").read_bytes()
    # timing and the registry's version number change run to run: put them back afterwards
    kept = {p: p.read_bytes() for p in (reports / "train_metrics.json", reports / "cbet_model_registration.json",
                                        reports / "train_loss.png")}  # fmt: skip
    shutil.rmtree(project / "data/06_models/blockpush/checkpoints")  # from scratch, not resumed
    try:
        run_in(["kedro", "run", "--pipelines", "train", "--namespaces", "blockpush"], project)
        assert {p.name: p.read_bytes() for p in policy_dir.iterdir()} == policy
        assert (reports / "train_history.json").read_bytes() == history
        assert "samples_per_s" in json.loads((reports / "train_metrics.json").read_text())
    finally:
        for path, data in kept.items():
            path.unlink()
            path.write_bytes(data)
    # the same bits: nothing to rerun
    assert "up to date" in run_in(["dvc", "status", *BLOCKPUSH_STAGES], project).stdout


def test_kedro_and_torchrun_train_data_parallel_with_rank_zero_logging(project):
    """`train.distributed.nproc_per_node: 2` starts two DDP workers from `kedro run`; torchrun runs
    the same training outside Kedro. Rank 0 logs each epoch into the run and writes the policy."""
    from mlflow.tracking import MlflowClient

    from cbet_pipeline.policy import Policy

    kept = {p: p.read_bytes() for folder in ("data/06_models/blockpush", "data/08_reporting/blockpush")
            for p in (project / folder).rglob("*") if p.is_file()}  # fmt: skip
    client = MlflowClient(tracking_uri=f"sqlite:///{project / 'mlflow.db'}")
    experiment = client.get_experiment_by_name("cbet_pipeline").experiment_id
    two = "blockpush.train.distributed.nproc_per_node=2,blockpush.train.optimization.num_threads=1"
    try:
        run_in(
            ["kedro", "run", "--pipelines", "train", "--namespaces", "blockpush", "--params", two], project
        )
        run = client.search_runs([experiment], order_by=["attributes.start_time DESC"], max_results=1)[0]
        assert (
            run.info.run_name == "train"
            and run.data.params["blockpush.train.distributed.nproc_per_node"] == "2"
        )
        assert [m.step for m in client.get_metric_history(run.info.run_id, "train.train_loss")] == [0, 1]
        policy = Policy.load(project / "data/06_models/blockpush/cbet")
        assert policy.metadata["epochs"] == 2
        # that run's recipe is the tiny one's (one thread), so its finished checkpoint would make
        # torchrun resume at its end, with no epoch left to log: start torchrun from scratch
        (project / "data/06_models/blockpush/checkpoints/cbet_last.pt").unlink()
        log = run_in([sys.executable, "-m", "torch.distributed.run", "--standalone", "--nproc-per-node", "2",
                    "-m", "cbet_pipeline.torchrun", "--dataset", "blockpush", "--env", "tiny"], project)  # fmt: skip
        run = client.search_runs([experiment], order_by=["attributes.start_time DESC"], max_results=1)[0]
        assert run.info.run_name == "torchrun train blockpush", log.stderr[-2000:]
        assert run.data.tags["world_size"] == "2"
        assert [m.step for m in client.get_metric_history(run.info.run_id, "train.train_loss")] == [0, 1]
        assert Policy.load(project / "data/06_models/blockpush/cbet").metadata["epochs"] == 2
    finally:
        for path, data in kept.items():
            path.write_bytes(data)
    assert "up to date" in run_in(["dvc", "status", *BLOCKPUSH_STAGES], project).stdout


def test_dvc_exp_run_with_a_changed_parameter(project):
    run_in(["dvc", "exp", "run", "evaluate@blockpush", "-S", "conf/base/parameters_evaluate.yml:blockpush.evaluate.seed=1"],
         project)  # fmt: skip
    shown = run_in(["dvc", "exp", "show", "--csv"], project).stdout
    assert "heldout_goal_score" in shown and "blockpush.evaluate.seed" in shown
    # header, workspace/main, the experiment
    assert len([line for line in shown.splitlines() if line.strip()]) >= 3


def test_a_nonsense_parameter_fails_the_run_before_its_first_node_and_keeps_every_output(project):
    outputs = [project / f"data/{d}/blockpush" for d in ("02_intermediate", "06_models")]
    before = [files_under(d) for d in outputs]
    proc = run_in(["kedro", "run", "--pipelines", "bins,train", "--namespaces", "blockpush", "--params",
                 "blockpush.train.optimization.epochs=-1"], project, check=False)  # fmt: skip
    log = proc.stdout + proc.stderr
    assert (
        proc.returncode != 0 and "parameters blockpush.train: TrainConfig.epochs must be at least 1" in log
    ), log[-3000:]
    assert "Running node" not in log
    assert [files_under(d) for d in outputs] == before


def test_bad_episode_stops_kedro_ingest_and_writes_nothing(project):
    out_dir = project / "data/02_intermediate/blockpush"
    before = files_under(out_dir)
    victim = project / "data/01_raw/blockpush/episode_000003/streams.npz"
    saved = victim.read_bytes()
    with np.load(victim) as z:
        streams = {k: z[k] for k in z.files}
    streams["state"][2, 0] = np.nan
    victim.unlink()  # DVC links outs from its cache: replace the file, never write through it
    np.savez(victim, **streams)
    try:
        proc = run_in(
            ["kedro", "run", "--pipeline", "ingest", "--namespaces", "blockpush"], project, check=False
        )  # singular form too
        assert proc.returncode != 0
        log = proc.stdout + proc.stderr
        assert "episode_000003" in log and "NaN" in log
        assert files_under(out_dir) == before
        proc = run_in(["kedro", "run", "--pipelines", "ingest", "--namespaces", "blockpush", "--params",
                     "blockpush.ingest.skip_bad_episodes=true"], project)  # fmt: skip
        report = (project / "data/02_intermediate/blockpush/ingest_report.json").read_text()
        assert "episode_000003" in report
        assert read_table(out_dir / "episodes.parquet").num_rows == 5
    finally:
        victim.unlink()
        victim.write_bytes(saved)


def test_an_import_source_through_dvc_is_the_ingest_stages_dependency(project):
    """The LeRobot export of block push (cameras in lerobot's AV1), put back as an import
    source in dvc.yaml: `dvc repro` ingests it, and a change to it makes ingest out of date."""
    run_in(["dvc", "repro", "export@blockpush"], project)
    ours = read_table(project / "data/02_intermediate/blockpush/steps.parquet")
    source = project / "data/01_raw/imported/blockpush"
    shutil.copytree(project / "data/09_export/blockpush/lerobot", source)
    dvc_yaml = project / "dvc.yaml"
    text = dvc_yaml.read_text()
    default = 'blockpush: {run_options: "", source: data/01_raw/blockpush}'
    assert default in text
    dvc_yaml.write_text(text.replace(default, "blockpush: {run_options: --env import_lerobot, source: "
                                              "data/01_raw/imported/blockpush}"))  # fmt: skip
    try:
        run_in(["dvc", "repro", "ingest@blockpush"], project)
        steps = read_table(project / "data/02_intermediate/blockpush/steps.parquet")
        assert steps.column("state").equals(ours.column("state"))
        assert {"overhead_frame", "front_frame"} <= set(steps.column_names)  # frames inside shared MP4s
        lock = yaml.safe_load((project / "dvc.lock").read_text())["stages"]["ingest@blockpush"]
        assert "data/01_raw/imported/blockpush" in [d["path"] for d in lock["deps"]]
        assert "up to date" in run_in(["dvc", "status", "ingest@blockpush"], project).stdout
        (source / "meta/info.json").write_text((source / "meta/info.json").read_text() + "\n")
        status = run_in(["dvc", "status", "ingest@blockpush"], project).stdout
        assert "changed deps" in status and "data/01_raw/imported/blockpush" in status
    finally:
        dvc_yaml.write_text(text)
