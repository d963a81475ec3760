"""The shared MLflow server (`make mlflow-server`, scripts/mlflow_server.sh), real processes
throughout: PostgreSQL and `mlflow server` with proxied artifacts start on a free loopback
port in a fresh folder; the tiny block-push chain runs with `kedro run --env server` (the
server environment's mlflow.yml, pointed at that port, with the tiny parameters beside it);
the run, its artifacts and the registered model are then read back through the server, the
run straight out of PostgreSQL, and the policy loaded from `models:/` with only the URL."""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from tests.conftest import PROJECT_ROOT, mlflow_tracking_uri

SCRIPT = PROJECT_ROOT / "scripts/mlflow_server.sh"
MODEL = "cbet-blockpush-tiny"  # conf/tiny/parameters_train.yml
PG_ROLE, PG_PORT = "mlflow", 5432  # the script's database, role and socket number


def _pg_bindir() -> str | None:
    proc = subprocess.run([str(SCRIPT), "pg-bindir"], capture_output=True, text=True, timeout=30)
    return proc.stdout.strip() if proc.returncode == 0 else None


pytestmark = [
    pytest.mark.integration,
    pytest.mark.skipif(
        _pg_bindir() is None,
        reason="PostgreSQL's programs (initdb, pg_ctl) are not installed: `make setup` installs them "
        "(scripts/install_system_deps.sh, Debian's postgresql package)",
    ),
]


@dataclass(frozen=True)
class Server:
    url: str
    folder: Path  # MLFLOW_SERVER_DIR: postgres/ (database and socket), artifacts/


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _env(**extra: str) -> dict[str, str]:
    env = {
        k: v
        for k, v in os.environ.items()
        if k not in ("MLFLOW_TRACKING_URI", "MLFLOW_REGISTRY_URI", "KEDRO_ENV")
    }
    # this venv's mlflow and kedro
    path = os.pathsep.join([str(Path(sys.executable).parent), env.get("PATH", "")])
    return {
        **env,
        "PATH": path,
        "KEDRO_DISABLE_TELEMETRY": "true",
        "MUJOCO_GL": "egl",
        "COLUMNS": "250",
        **extra,
    }


def _wait_healthy(url: str, proc: subprocess.Popen, log: Path, timeout: float = 180) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise AssertionError(f"the MLflow server exited ({proc.returncode}):\n{log.read_text()[-5000:]}")
        try:
            with urllib.request.urlopen(f"{url}/health", timeout=2) as response:
                if response.status == 200:
                    return
        except OSError:
            pass
        time.sleep(0.5)
    raise AssertionError(
        f"the MLflow server did not answer on {url} in {timeout:.0f} s:\n{log.read_text()[-5000:]}"
    )


@pytest.fixture(scope="module")
def server():
    """`scripts/mlflow_server.sh start` on a free port, in a fresh folder; stopped (MLflow and
    PostgreSQL) however the tests end."""
    # Not under pytest's 0700 tmp folder: as root, PostgreSQL runs as an unprivileged user, who
    # must be able to reach its data folder. Short, too: the socket's path has a length limit.
    top = Path(tempfile.mkdtemp(prefix="cbet-mls-"))
    top.chmod(0o711)
    folder, port = top / "server", _free_port()
    env = _env(MLFLOW_SERVER_DIR=str(folder), MLFLOW_PORT=str(port), MLFLOW_WORKERS="1")
    log_path = top / "server.log"
    proc = None
    try:
        with open(log_path, "w") as log:
            proc = subprocess.Popen([str(SCRIPT), "start"], env=env, stdout=log, stderr=subprocess.STDOUT,
                                    start_new_session=True)  # fmt: skip
        url = f"http://127.0.0.1:{port}"
        _wait_healthy(url, proc, log_path)
        yield Server(url, folder)
    finally:
        if proc is not None and proc.poll() is None:
            # the script's trap stops the server's processes, then PostgreSQL
            proc.send_signal(signal.SIGTERM)
            try:
                proc.wait(timeout=60)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        subprocess.run([str(SCRIPT), "stop"], env=env, capture_output=True, timeout=120)  # whatever is left
        shutil.rmtree(top, ignore_errors=True)


@pytest.fixture(scope="module")
def trained(server: Server, tmp_path_factory) -> Path:
    """The project's configuration in a fresh folder, its `server` environment pointed at the
    test's server and given the tiny parameters, after one `kedro run --env server` of the
    block-push chain up to a registered policy."""
    root = tmp_path_factory.mktemp("server-client") / "project"
    shutil.copytree(PROJECT_ROOT / "conf", root / "conf", ignore=shutil.ignore_patterns("local"))
    (root / "conf/local").mkdir()
    shutil.copy2(PROJECT_ROOT / "pyproject.toml", root / "pyproject.toml")
    (root / "src").mkdir()  # Kedro wants a source folder; the package is the installed one
    for params in (PROJECT_ROOT / "conf/tiny").glob("parameters_*.yml"):
        shutil.copy2(params, root / "conf/server" / params.name)
    mlflow_yml = root / "conf/server/mlflow.yml"
    text = mlflow_yml.read_text()
    assert text.count("http://127.0.0.1:5000") == 2  # tracking and registry
    mlflow_yml.write_text(text.replace("http://127.0.0.1:5000", server.url))

    cmd = [sys.executable, "-m", "kedro", "run", "--env", "server", "--pipelines", "collect,ingest,bins,train",
           "--namespaces", "blockpush"]  # fmt: skip
    proc = subprocess.run(cmd, cwd=root, env=_env(), capture_output=True, text=True, timeout=600)
    if proc.returncode != 0:
        raise AssertionError(
            f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stdout[-3000:]}\n{proc.stderr[-5000:]}"
        )
    return root


def test_the_run_artifacts_and_model_live_in_the_server(server: Server, trained: Path):
    import psycopg2
    from mlflow.tracking import MlflowClient

    client = MlflowClient(tracking_uri=server.url, registry_uri=server.url)
    experiment = client.get_experiment_by_name("cbet_pipeline")
    assert experiment.artifact_location.startswith("mlflow-artifacts:/")  # proxied, not a path on some disk
    (run,) = client.search_runs([experiment.experiment_id])
    run_id = run.info.run_id
    assert run.info.status == "FINISHED" and run.info.artifact_uri.startswith("mlflow-artifacts:/")
    # the project's hooks ran
    assert run.data.tags["cbet.dataset"] == "blockpush" and "cbet.pid" in run.data.tags
    assert run.data.params["blockpush.train.optimization.epochs"] == "2"  # the tiny parameters
    assert [m.step for m in client.get_metric_history(run_id, "train.train_loss")] == [0, 1]
    assert "play_data.png" in {a.path for a in client.list_artifacts(run_id)}

    version = client.get_model_version(MODEL, "1")
    assert version.run_id == run_id
    download_uri = client.get_model_version_download_uri(MODEL, "1")
    assert download_uri.startswith("mlflow-artifacts:/"), (
        download_uri,
        version.source,
    )  # fetched through the server

    # the client wrote nothing of MLflow's to its own disk; the server holds the files
    assert not [p for p in ("mlflow.db", "mlruns", "mlartifacts") if (trained / p).exists()]
    assert list((server.folder / "artifacts").rglob("play_data.png"))
    assert list((server.folder / "artifacts").rglob("MLmodel"))

    # and PostgreSQL holds the run and the model version
    with psycopg2.connect(
        host=str(server.folder / "postgres"), port=PG_PORT, dbname=PG_ROLE, user=PG_ROLE
    ) as db:
        with db.cursor() as cur:
            cur.execute("SELECT status, artifact_uri FROM runs WHERE run_uuid = %s", (run_id,))
            assert cur.fetchall() == [("FINISHED", run.info.artifact_uri)]
            cur.execute("SELECT version, run_id FROM model_versions WHERE name = %s", (MODEL,))
            assert cur.fetchall() == [(1, run_id)]
    db.close()


def test_the_registered_policy_loads_through_the_server(server: Server, trained: Path):
    from cbet_pipeline.policy import Policy

    with mlflow_tracking_uri(server.url):  # another test of this process may have set one explicitly
        policy = Policy.load(f"models:/{MODEL}/1", seed=0)
    local = Policy.load(trained / "data/06_models/blockpush/cbet", seed=0)
    obs = np.zeros((2, 16), np.float32)
    policy.reset(2)
    local.reset(2)
    np.testing.assert_array_equal(policy.act_batch(obs, obs), local.act_batch(obs, obs))
