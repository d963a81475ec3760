"""MLflow runs end as what happened to them, on a real sqlite store: a `kedro run` stopped by
SIGTERM or SIGINT ends its runs KILLED, and runs left RUNNING by dead processes of this host
are marked KILLED, while other hosts' and live processes' runs are left alone."""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest
from mlflow.tracking import MlflowClient

from cbet_pipeline.tracking.lineage import data_version, dvc_locked_versions
from cbet_pipeline.tracking.liveness import (
    HOST_TAG,
    PID_TAG,
    PROCESS_START_TAG,
    mark_stale_runs_killed,
    process_start,
    process_tags,
)
from cbet_pipeline.tracking.runs import PARENT_RUN_TAG
from cbet_pipeline.tracking.signals import EndRunsOnSignal


@pytest.fixture(scope="module")
def empty_store(tmp_path_factory) -> Path:
    """An initialised MLflow sqlite database (creating the tables takes seconds), copied by each test."""
    db = tmp_path_factory.mktemp("mlflow") / "mlflow.db"
    MlflowClient(tracking_uri=f"sqlite:///{db}").search_experiments()
    return db


@pytest.fixture
def store(empty_store: Path, tmp_path: Path) -> tuple[str, MlflowClient]:
    db = Path(shutil.copy(empty_store, tmp_path / "mlflow.db"))
    uri = f"sqlite:///{db}"
    return uri, MlflowClient(tracking_uri=uri)


def dead_pid() -> int:
    """The pid of a process that has exited (and been reaped)."""
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def status(client: MlflowClient, run_id: str) -> str:
    return client.get_run(run_id).info.status


def test_only_runs_of_dead_processes_on_this_host_are_marked_killed(store):
    _, client = store
    experiment = client.create_experiment("stale")
    host, gone = socket.gethostname(), str(dead_pid())

    def run(**tags) -> str:
        return client.create_run(experiment, tags=tags).info.run_id

    dead = run(**{HOST_TAG: host, PID_TAG: gone})
    dead_child = run(**{PARENT_RUN_TAG: dead})  # nested under the dead run, untagged
    live = run(**process_tags())
    reused_pid = run(**{HOST_TAG: host, PID_TAG: str(os.getpid()), PROCESS_START_TAG: "another-boot/1"})
    other_host = run(**{HOST_TAG: "another-host", PID_TAG: gone})
    untagged = run()
    finished = run(**{HOST_TAG: host, PID_TAG: gone})
    client.set_terminated(finished, "FINISHED")

    killed = mark_stale_runs_killed(experiment, client)

    assert killed == sorted([dead, dead_child, reused_pid])
    for run_id in killed:
        assert status(client, run_id) == "KILLED"
    for run_id in (live, other_host, untagged):
        assert status(client, run_id) == "RUNNING"
    assert status(client, finished) == "FINISHED"
    assert process_start(os.getpid()) == process_tags()[PROCESS_START_TAG]


SLEEPY_PIPELINE = """
import os
import time
from pathlib import Path

import mlflow
from kedro.pipeline import Pipeline, node


def sleep():
    with mlflow.start_run(nested=True) as child:  # a nested run, killed with its parent
        Path(os.environ["SLEEPY_READY"]).write_text(child.info.run_id)
        time.sleep(60)
    return 1


def register_pipelines():
    return {"__default__": Pipeline([node(sleep, None, "slept", name="sleep")])}
"""


def kedro_project(root: Path, tracking_uri: str) -> Path:
    """A one-node Kedro project that sleeps in a nested MLflow run, with this project's hooks
    (settings.HOOKS) beside kedro-mlflow's, which registers itself."""
    files = {
        "pyproject.toml": '[tool.kedro]\npackage_name = "sleepy"\nproject_name = "sleepy"\n'
                          'kedro_init_version = "1.7.0"\nsource_dir = "src"\n',
        "conf/base/mlflow.yml": f"server:\n  mlflow_tracking_uri: {tracking_uri}\n"
                                "tracking:\n  experiment:\n    name: sleepy\n",
        "conf/base/catalog.yml": "{}\n",
        "conf/base/parameters.yml": "{}\n",
        "conf/local/.keep": "",
        "src/sleepy/__init__.py": "",
        "src/sleepy/settings.py": "from cbet_pipeline.settings import HOOKS  # noqa: F401\n",
        "src/sleepy/pipeline_registry.py": textwrap.dedent(SLEEPY_PIPELINE),
    }  # fmt: skip
    for name, text in files.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(text)
    return root


def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


@pytest.mark.slow
@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_a_signalled_kedro_run_ends_its_runs_killed(store, tmp_path: Path, signum: int):
    uri, client = store
    project = kedro_project(tmp_path / "project", uri)
    experiment = client.create_experiment("sleepy")
    stale = client.create_run(experiment, tags={HOST_TAG: socket.gethostname(), PID_TAG: str(dead_pid())})
    ready = tmp_path / "ready"
    env = {**os.environ, "SLEEPY_READY": str(ready), "KEDRO_DISABLE_TELEMETRY": "true", "COLUMNS": "200",
           "PYTHONPATH": os.pathsep.join([str(project / "src"), os.environ.get("PYTHONPATH", "")])}  # fmt: skip
    with open(tmp_path / "kedro.log", "w") as log:
        # a terminal's run, whatever started the suite: a background job inherits SIGINT ignored,
        # and the hooks rightly leave an ignored signal ignored (the next test)
        proc = subprocess.Popen([sys.executable, "-m", "kedro", "run"], cwd=project, env=env, stdout=log,
                                stderr=subprocess.STDOUT, preexec_fn=_default_sigint)  # fmt: skip
    try:
        deadline = time.monotonic() + 60
        while not ready.is_file() or not ready.read_text():
            assert proc.poll() is None, (tmp_path / "kedro.log").read_text()[-3000:]
            assert time.monotonic() < deadline, "the pipeline never reached its node"
            time.sleep(0.1)
        child = client.get_run(ready.read_text())
        parent = child.data.tags[PARENT_RUN_TAG]
        assert status(client, parent) == "RUNNING" and status(client, child.info.run_id) == "RUNNING"
        assert client.get_run(parent).data.tags[PID_TAG] == str(proc.pid)
        assert status(client, stale.info.run_id) == "KILLED"  # cleared when this run started

        proc.send_signal(signum)
        returncode = proc.wait(timeout=30)
    finally:
        proc.kill()
        proc.wait()
    output = (tmp_path / "kedro.log").read_text()
    assert returncode != 0, output[-3000:]
    if signum == signal.SIGTERM:
        assert returncode == -signal.SIGTERM  # still dies of the signal, as without the hooks
    else:
        assert "Aborted!" in output, output[-3000:]  # a KeyboardInterrupt, as kedro's CLI reports one
    assert status(client, parent) == "KILLED", output[-3000:]
    assert status(client, child.info.run_id) == "KILLED"


def test_handlers_are_put_back_and_an_ignored_signal_stays_ignored():
    outer = {signum: signal.getsignal(signum) for signum in EndRunsOnSignal.SIGNALS}
    # a known start whatever started pytest (a background job of a script has SIGINT ignored)
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    before = {signum: signal.getsignal(signum) for signum in EndRunsOnSignal.SIGNALS}
    signal.signal(signal.SIGHUP, signal.SIG_IGN)  # as under nohup
    try:
        with EndRunsOnSignal() as on_signal:
            assert signal.getsignal(signal.SIGTERM) == on_signal._on_signal
            assert signal.getsignal(signal.SIGINT) == on_signal._on_signal
            assert signal.getsignal(signal.SIGHUP) is signal.SIG_IGN
        after = {signum: signal.getsignal(signum) for signum in EndRunsOnSignal.SIGNALS}
        assert after == {**before, signal.SIGHUP: signal.SIG_IGN}
    finally:
        for signum, handler in outer.items():
            signal.signal(signum, handler)


def test_data_version_is_dvcs_md5_only_while_the_lock_still_describes_the_data(tmp_path):
    from dvc.repo import Repo

    Repo.init(str(tmp_path), no_scm=True).close()
    (tmp_path / ".dvc/config").write_text("")  # as a `git archive` of a git project has it: no git, no no_scm
    tables = tmp_path / "data/02_intermediate/toy"
    tables.mkdir(parents=True)
    (tables / "steps.parquet").write_bytes(b"x" * 10)
    (tmp_path / "dvc.yaml").write_text(
        "stages:\n  ingest:\n    matrix:\n      dataset: [toy]\n    cmd: kedro run\n"
        "    outs:\n      - data/02_intermediate/${item.dataset}\n"
    )
    lock = (
        "schema: '2.0'\nstages:\n  {name}:\n    cmd: kedro run\n    outs:\n"
        "    - path: data/02_intermediate/toy\n      hash: md5\n      md5: abc.dir\n      size: 10\n      nfiles: 1\n"
    )
    (tmp_path / "dvc.lock").write_text(lock.format(name="ingest@toy"))
    locked = dvc_locked_versions(tmp_path)
    # a file inside the tracked folder
    assert data_version(tables / "steps.parquet", locked) == "abc.dir"
    (tables / "steps.parquet").write_bytes(b"y" * 11)  # changed by a plain `kedro run`: the lock is stale
    assert data_version(tables, locked).startswith("untracked:")
    # a lock entry of a stage dvc.yaml no longer has is no record of the data
    (tmp_path / "dvc.lock").write_text(lock.format(name="ingest@gone"))
    assert dvc_locked_versions(tmp_path) == {}
    assert dvc_locked_versions(tmp_path / "data") == {}  # no dvc.lock there
