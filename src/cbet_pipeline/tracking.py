"""MLflow helpers shared by the stages: live per-epoch metrics, the policy as a model, and
runs that end as what they were.

A run is tagged with the host and process that opened it, so that a run left RUNNING by a
process that is gone (SIGKILL, power loss) can be told from one still in progress and marked
KILLED the next time a run starts on that host:

    mlflow.set_tags(process_tags())
    mark_stale_runs_killed(experiment_id)
    with EndRunsOnSignal(run_ids=[run_id]):      # SIGTERM, SIGINT, SIGHUP: runs end KILLED
        ...
"""

from __future__ import annotations

import hashlib
import logging
import math
import os
import signal
import socket
import subprocess
import threading
import time
import warnings
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from types import FrameType
from typing import Any

import mlflow
import psutil
import yaml
from kedro.pipeline import Pipeline
from mlflow.data.dataset_source_registry import resolve_dataset_source
from mlflow.data.meta_dataset import MetaDataset
from mlflow.entities import Metric, Run, RunStatus
from mlflow.tracking import MlflowClient

from cbet_pipeline.metrics import finite_metrics
from cbet_pipeline.policy import Policy, VisualPolicy

log = logging.getLogger(__name__)

HOST_TAG = "cbet.host"
PID_TAG = "cbet.pid"
PROCESS_START_TAG = "cbet.process_start"  # with the pid, tells a reused pid from the original process
PARENT_RUN_TAG = "mlflow.parentRunId"
GIT_COMMIT_TAG = "cbet.git_commit"  # the commit of the code that ran, "+dirty" with local changes
DATASET_TAG = "cbet.dataset"  # the datasets (Kedro namespaces) a run's nodes belong to
DATA_VERSION_TAG_PREFIX = (
    "cbet.data_version."  # + input name: its DVC md5 (dvc.lock), or "untracked:<digest>"
)
# MLflow 3's UI opens an experiment of no kind on its GenAI "first trace" page; this kind
# makes it open on the runs table
EXPERIMENT_KIND_TAG, MODEL_TRAINING = "mlflow.experimentKind", "custom_model_development"
RUNNING = RunStatus.to_string(RunStatus.RUNNING)
KILLED = RunStatus.to_string(RunStatus.KILLED)


def log_epoch_metrics(epoch: int, record: dict, prefix: str = "") -> None:
    """Per-epoch losses into the active run (kedro-mlflow opens one per `kedro run`)."""
    if mlflow.active_run() is None:
        return
    mlflow.log_metrics(_epoch_metrics(record, prefix), step=epoch)


def _epoch_metrics(record: dict, prefix: str) -> dict[str, float]:
    """An epoch record's finite values under `prefix` (the epoch itself is the step)."""
    return {f"{prefix}{k}": float(v) for k, v in record.items() if k != "epoch" and math.isfinite(float(v))}


@dataclass(frozen=True)
class EpochMetricsLogger:
    """`log_epoch_metrics` into one run named by id: picklable, so rank 0 of a data-parallel
    training, in a worker process, logs into the run of the `kedro run` that started it."""

    run_id: str | None
    tracking_uri: str
    prefix: str = ""

    @classmethod
    def for_active_run(cls, prefix: str = "") -> EpochMetricsLogger:
        run = mlflow.active_run()
        return cls(run.info.run_id if run else None, mlflow.get_tracking_uri(), prefix)

    def __call__(self, epoch: int, record: dict) -> None:
        if self.run_id is None:
            return
        now = int(time.time() * 1000)
        metrics = [Metric(k, v, now, epoch) for k, v in _epoch_metrics(record, self.prefix).items()]
        MlflowClient(self.tracking_uri).log_batch(self.run_id, metrics=metrics)


@dataclass(frozen=True)
class PolicyRegistration:
    """A trained policy and the MLflow model name to register it under (None: logged, not registered)."""

    policy: Policy | VisualPolicy
    registered_model_name: str | None


def log_policy_model(model_dir: str | Path, registered_model_name: str | None) -> str | None:
    """Log the policy folder as an MLflow model in the active run and register it.

    Returns the model URI (`models:/<name>/<version>` when registered), or None without a run.
    """
    if mlflow.active_run() is None:
        return None
    info = mlflow.pyfunc.log_model(
        name="policy",
        python_model=str(Path(__file__).with_name("mlflow_policy_model.py")),  # from code: no pickles
        artifacts={"policy": str(model_dir)},
        registered_model_name=registered_model_name or None,
    )
    if registered_model_name and info.registered_model_version is not None:
        return f"models:/{registered_model_name}/{info.registered_model_version}"
    return info.model_uri


def log_artifact_dir(path: str | Path, artifact_path: str) -> None:
    """Log every file under `path` (e.g. rollout videos) into the active run."""
    path = Path(path)
    if mlflow.active_run() is None or not path.is_dir():
        return
    mlflow.log_artifacts(str(path), artifact_path=artifact_path)


# ------------------------------------------------------------------- whose run is it
def process_start(pid: int) -> str | None:
    """When process `pid` started (seconds since the epoch, to the kernel's clock tick), or None
    where it cannot be told: with the pid, it tells a reused pid from the original process."""
    try:
        return f"{psutil.Process(pid).create_time():.2f}"
    except (psutil.NoSuchProcess, psutil.AccessDenied, ValueError):
        return None


def process_tags(pid: int | None = None) -> dict[str, str]:
    """The tags naming the process `pid` (this one by default) on this host."""
    pid = os.getpid() if pid is None else pid
    tags = {HOST_TAG: socket.gethostname(), PID_TAG: str(pid)}
    if (start := process_start(pid)) is not None:
        tags[PROCESS_START_TAG] = start
    return tags


def git_commit_tags(directory: str | Path = ".") -> dict[str, str]:
    """{GIT_COMMIT_TAG: commit} of the git checkout at `directory` (none outside one)."""
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=directory, capture_output=True, text=True,
                                timeout=10, check=True).stdout.strip()  # fmt: skip
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=directory,
                               capture_output=True, text=True, timeout=10, check=True).stdout.strip()  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return {}
    return {GIT_COMMIT_TAG: commit + ("+dirty" if dirty else "")}


def dataset_tags(namespaces: Iterable[str | None]) -> dict[str, str]:
    """{DATASET_TAG: "blockpush"}: the datasets (first part of each node's namespace) a run
    covers, comma-separated when it covers several; none for nodes outside any dataset."""
    names = sorted({ns.split(".")[0] for ns in namespaces if ns})
    return {DATASET_TAG: ",".join(names)} if names else {}


def dvc_locked_versions(lock_file: str | Path = "dvc.lock") -> dict[str, dict]:
    """{path: DVC's record of it (md5, size, nfiles)} for every output `lock_file` records
    (none without one). Under `dvc repro` the stages upstream of the running one are recorded
    before it starts. Read as YAML, not through `dvc.repo.Repo(root).index`: DVC's index costs
    about 2 s to import and build in every `kedro run` (the suite starts dozens), and dvc.lock's
    `outs` entries (path, md5, size, nfiles) are DVC's documented file format."""
    lock_file = Path(lock_file)
    if not lock_file.is_file():
        return {}
    stages = (yaml.safe_load(lock_file.read_text()) or {}).get("stages", {})
    return {out["path"]: out for stage in stages.values() for out in stage.get("outs", []) if "md5" in out}


def _files(path: Path) -> list[Path]:
    return sorted(p for p in path.rglob("*") if p.is_file()) if path.is_dir() else [path]


def _still_recorded(path: Path, record: dict) -> bool:
    """Whether DVC's record still describes `path` (its size and file count): a plain `kedro
    run` after `dvc repro` changes the data without updating dvc.lock."""
    files = _files(path)
    if "size" in record and sum(f.stat().st_size for f in files) != record["size"]:
        return False
    return "nfiles" not in record or len(files) == record["nfiles"]


def _fingerprint(path: Path) -> str:
    """A cheap digest of files' names, sizes and modification times (data DVC does not track)."""
    h = hashlib.md5()
    for f in _files(path):
        st = f.stat()
        h.update(
            f"{f.relative_to(path) if path.is_dir() else f.name}:{st.st_size}:{st.st_mtime_ns}\n".encode()
        )
    return h.hexdigest()


def data_version(path: str | Path, locked: dict[str, dict], root: str | Path = ".") -> str:
    """The DVC md5 of `path` (or of the tracked folder holding it) while dvc.lock still
    describes it, else "untracked:<digest>"."""
    path = Path(path)
    try:
        rel = path.resolve().relative_to(Path(root).resolve())
    except ValueError:
        rel = path
    for candidate in (rel, *rel.parents):
        record = locked.get(candidate.as_posix())
        if record is not None:
            if _still_recorded(Path(root) / candidate, record):
                return record["md5"]
            break
    return f"untracked:{_fingerprint(path)}"


def log_input_datasets(inputs: dict[str, Path], context: str, root: str | Path = ".") -> dict[str, str]:
    """Log each existing input as an MLflow dataset input (name, digest, source: the runs
    table's Dataset column) and tag the run with each one's DVC data version."""
    locked = dvc_locked_versions(Path(root) / "dvc.lock")
    tags = {}
    for name, path in inputs.items():
        if not Path(path).exists():
            continue
        version = data_version(path, locked, root)
        digest = version.removeprefix("untracked:").removesuffix(".dir")[:32]
        with warnings.catch_warnings():  # MLflow registers the local file source twice and says so
            warnings.filterwarnings("ignore", message="The specified dataset source can be interpreted")
            source = resolve_dataset_source(str(Path(path).resolve()))
        mlflow.log_input(MetaDataset(source, name=name, digest=digest), context=context)
        tags[f"{DATA_VERSION_TAG_PREFIX}{name}"] = version
    if tags:
        mlflow.set_tags(tags)
    return tags


def dataset_path(catalog: Any, name: str) -> Path | None:
    """The file or folder catalog entry `name` reads, from its resolved configuration (an
    MLflow artifact wrapper's inner dataset too); None for a dataset without a path."""
    config = catalog.config_resolver.resolve_pattern(name)
    for part in (config, config.get("dataset") if isinstance(config.get("dataset"), dict) else {}):
        for key in ("filepath", "path"):
            if part.get(key):
                return Path(str(part[key]))
    return None


def data_inputs(pipeline: Pipeline, catalog: Any) -> dict[str, Path]:
    """{dataset name: path} of the files and folders a pipeline reads and does not write
    (parameters, descriptions and the paths handed to writers left out)."""
    out = {}
    for name in sorted(pipeline.inputs()):
        if name.startswith("params:") or name == "parameters" or name.endswith("dataset_description"):
            continue
        kind = catalog.get_type(name)
        if kind is None or kind.endswith("LocalPathDataset"):
            continue
        path = dataset_path(catalog, name)
        if path is not None:
            out[name] = path
    return out


def param_value(value: Any) -> str:
    """A param as MLflow stores it: text, cut to MLflow's 500-character limit for param values."""
    return str(value)[:500]


def find_or_create_parent_run(
    client: MlflowClient,
    experiment_id: str,
    tag: str,
    value: str,
    run_name: str,
    params: dict[str, Any] | None = None,
) -> str:
    """The oldest run tagged `tag`=`value`, or a new (terminated) one with those params: the
    parent that several processes' child runs share."""
    found = client.search_runs([experiment_id], filter_string=f"tags.`{tag}` = '{value}'",
                               order_by=["attributes.start_time ASC"], max_results=1)  # fmt: skip
    if found:
        return found[0].info.run_id
    run = client.create_run(experiment_id, run_name=run_name, tags={tag: value})
    for k, v in (params or {}).items():
        client.log_param(run.info.run_id, k, param_value(v))
    client.set_terminated(run.info.run_id)
    return run.info.run_id


def log_child_run(client: MlflowClient, experiment_id: str, parent_id: str, run_name: str, tags: dict[str, str],
                  params: dict[str, str], metrics: dict[str, float | None],
                  files: Iterable[tuple[str | Path, str]] = (), folders: Iterable[tuple[str | Path, str]] = ()) -> str:  # fmt: skip
    """A finished child run of `parent_id`: params, finite metrics, (path, artifact folder) files
    and folders."""
    run = client.create_run(experiment_id, run_name=run_name, tags={PARENT_RUN_TAG: parent_id, **tags})
    run_id = run.info.run_id
    for k, v in params.items():
        client.log_param(run_id, k, param_value(v))
    for k, v in finite_metrics(metrics).items():
        client.log_metric(run_id, k, v)
    for path, artifact_path in files:
        client.log_artifact(run_id, str(path), artifact_path=artifact_path)
    for path, artifact_path in folders:
        client.log_artifacts(run_id, str(path), artifact_path=artifact_path)
    client.set_terminated(run_id)
    return run_id


def child_runs(client: MlflowClient, experiment_id: str, parent_id: str) -> list[Run]:
    """Every child run of `parent_id`, newest first."""
    return client.search_runs([experiment_id], filter_string=f"tags.`{PARENT_RUN_TAG}` = '{parent_id}'",
                              order_by=["attributes.start_time DESC"], max_results=5000)  # fmt: skip


def annotate_run(
    client: MlflowClient, run_id: str, metrics: dict[str, float | None], note: str | None = None
) -> None:
    """Add finite metrics and a markdown note (the UI's Description) to a finished run."""
    for k, v in finite_metrics(metrics).items():
        client.log_metric(run_id, k, v)
    if note is not None:
        client.set_tag(run_id, "mlflow.note.content", note)


def active_experiment_id(client: MlflowClient, name: str = "cbet_pipeline") -> str:
    """The active run's experiment, else experiment `name` (created if missing)."""
    active = mlflow.active_run()
    if active is not None:
        return active.info.experiment_id
    experiment = client.get_experiment_by_name(name)
    return experiment.experiment_id if experiment else client.create_experiment(name)


def mark_model_training_experiment(experiment_id: str, client: MlflowClient | None = None) -> bool:
    """Give the experiment MLflow's model-training kind unless it has one; True if it was set."""
    client = client or MlflowClient()
    if EXPERIMENT_KIND_TAG in client.get_experiment(experiment_id).tags:
        return False
    client.set_experiment_tag(experiment_id, EXPERIMENT_KIND_TAG, MODEL_TRAINING)
    return True


def process_is_running(pid: int, start: str | None = None) -> bool:
    """Whether process `pid` of this host runs (a zombie does not) and, when `start` is
    given and can be checked, is the process that started then rather than a reuse of its pid."""
    if pid <= 0:
        return False
    try:
        if psutil.Process(pid).status() in (psutil.STATUS_ZOMBIE, psutil.STATUS_DEAD):
            return False
    except psutil.NoSuchProcess:
        return False
    except psutil.AccessDenied:
        pass  # alive, another user's
    now = process_start(pid)
    return start is None or now is None or now == start


def _is_stale(run: Run, host: str) -> bool:
    tags = run.data.tags
    if tags.get(HOST_TAG) != host:
        return False  # another host's processes cannot be checked from here
    try:
        pid = int(tags[PID_TAG])
    except (KeyError, ValueError):
        return False
    return not process_is_running(pid, tags.get(PROCESS_START_TAG))


def _running_runs(client: MlflowClient, experiment_ids: list[str]) -> list[Run]:
    runs, token = [], None
    while True:
        page = client.search_runs(experiment_ids, f"attributes.status = '{RUNNING}'", max_results=1000,
                                  page_token=token)  # fmt: skip
        runs += page
        token = page.token
        if not token:
            return runs


def _with_running_children(running: list[Run], run_ids: set[str]) -> set[str]:
    """`run_ids` and every RUNNING run nested (at any depth) under them."""
    found = set(run_ids)
    while True:
        more = {r.info.run_id for r in running if r.data.tags.get(PARENT_RUN_TAG) in found} - found
        if not more:
            return found
        found |= more


def mark_stale_runs_killed(
    experiment_ids: str | Iterable[str], client: MlflowClient | None = None, host: str | None = None
) -> list[str]:
    """Mark KILLED the RUNNING runs of these experiments that a process of this host opened
    and that process is gone, with the runs nested under them; returns their ids.

    Runs of other hosts, of live processes, and untagged runs are left alone."""
    client = client or MlflowClient()
    host = host or socket.gethostname()
    experiment_ids = [experiment_ids] if isinstance(experiment_ids, str) else list(experiment_ids)
    running = _running_runs(client, experiment_ids)
    stale = {r.info.run_id for r in running if _is_stale(r, host)}
    stale = _with_running_children([r for r in running if HOST_TAG not in r.data.tags], stale)
    for run_id in sorted(stale):
        client.set_terminated(run_id, KILLED)
    return sorted(stale)


def end_runs(status: str, run_ids: Iterable[str] = (), client: MlflowClient | None = None) -> list[str]:
    """End with `status` this thread's active runs (innermost first), the RUNNING ones of
    `run_ids` (say, opened in other threads) and the RUNNING runs nested under any of them;
    returns the ids of the runs ended."""
    client = client or MlflowClient()
    roots = []
    while (run := mlflow.active_run()) is not None:
        roots.append(run.info)
        mlflow.end_run(status)
    active = {r.run_id for r in roots}  # kedro-mlflow may have stacked its run twice
    roots += [client.get_run(run_id).info for run_id in run_ids]
    if not roots:
        return []
    running = _running_runs(client, sorted({r.experiment_id for r in roots}))
    to_end = _with_running_children(running, {r.run_id for r in roots}) & {r.info.run_id for r in running}
    for run_id in sorted(to_end):
        client.set_terminated(run_id, status)
    return sorted(active | to_end)


class EndRunsOnSignal:
    """While installed, SIGTERM, SIGINT and SIGHUP end this process's MLflow runs as KILLED,
    then act as they did before: SIGINT raises KeyboardInterrupt, a default SIGTERM or SIGHUP
    kills the process (so it reports death by that signal), a Python handler is called.

    Without it, SIGTERM kills Python with no cleanup and leaves the run RUNNING, and SIGINT
    lets MLflow's exit hook end only the innermost run, as FINISHED. A signal ignored when
    installing (`nohup` ignores SIGHUP) stays ignored. Handlers can only be installed from the
    main thread; elsewhere `install` does nothing.
    """

    SIGNALS = (signal.SIGTERM, signal.SIGINT, signal.SIGHUP)

    def __init__(self, run_ids: Iterable[str] = (), client: MlflowClient | None = None):
        self.run_ids = list(run_ids)
        self.client = client
        self._previous: dict[int, Any] = {}
        self._pid = os.getpid()

    def install(self) -> EndRunsOnSignal:
        if self._previous or threading.current_thread() is not threading.main_thread():
            return self  # installed already, or signal handlers cannot be set from here
        self._pid = os.getpid()
        for signum in self.SIGNALS:
            previous = signal.getsignal(signum)
            if previous is signal.SIG_IGN:
                continue
            self._previous[signum] = previous
            signal.signal(signum, self._on_signal)
        return self

    def restore(self) -> None:
        """Put back the handlers found at `install`."""
        for signum, previous in self._previous.items():
            signal.signal(signum, signal.SIG_DFL if previous is None else previous)
        self._previous.clear()

    def __enter__(self) -> EndRunsOnSignal:
        return self.install()

    def __exit__(self, *exc_info: object) -> None:
        self.restore()

    def _on_signal(self, signum: int, frame: FrameType | None) -> None:
        previous = self._previous.get(signum, signal.SIG_DFL)
        self.restore()  # a second signal acts at once, as it would have without us
        if os.getpid() == self._pid:  # a forked child inherits the handler, not the runs
            try:
                ended = end_runs(KILLED, self.run_ids, self.client)
                log.warning("%s: MLflow run(s) %s ended as KILLED", signal.Signals(signum).name, ended)
            except Exception:  # the store may be unreachable or locked: the process must still stop
                log.exception("could not mark the MLflow runs KILLED")
        if callable(previous):
            previous(signum, frame)  # Python's SIGINT handler raises KeyboardInterrupt
        elif signum == signal.SIGINT:
            raise KeyboardInterrupt
        else:
            signal.signal(signum, signal.SIG_DFL)
            os.kill(os.getpid(), signum)
