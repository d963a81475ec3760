"""Metrics into MLflow runs, parent and child runs, and ending runs with a status."""

from __future__ import annotations

import time
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mlflow
from mlflow.entities import Metric, Run, RunStatus
from mlflow.tracking import MlflowClient

from cbet_pipeline.metrics import finite_metrics

PARENT_RUN_TAG = "mlflow.parentRunId"
# MLflow 3's UI opens an experiment of no kind on its GenAI "first trace" page; this kind
# makes it open on the runs table
EXPERIMENT_KIND_TAG, MODEL_TRAINING = "mlflow.experimentKind", "custom_model_development"
RUNNING = RunStatus.to_string(RunStatus.RUNNING)
KILLED = RunStatus.to_string(RunStatus.KILLED)
MAX_METRICS_PER_BATCH = 1000  # MLflow's limit on one log_batch call


def log_epoch_metrics(epoch: int, record: dict, prefix: str = "") -> None:
    """Per-epoch losses into the active run (kedro-mlflow opens one per `kedro run`)."""
    if mlflow.active_run() is None:
        return
    mlflow.log_metrics(_epoch_metrics(record, prefix), step=epoch)


def _epoch_metrics(record: dict, prefix: str) -> dict[str, float]:
    """An epoch record's finite values under `prefix` (the epoch itself is the step)."""
    return {f"{prefix}{k}": v for k, v in finite_metrics(record).items() if k != "epoch"}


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


def log_artifact_dir(path: str | Path, artifact_path: str) -> None:
    """Log every file under `path` (e.g. rollout videos) into the active run."""
    path = Path(path)
    if mlflow.active_run() is None or not path.is_dir():
        return
    mlflow.log_artifacts(str(path), artifact_path=artifact_path)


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
                  files: Iterable[tuple[str | Path, str]] = (), folders: Iterable[tuple[str | Path, str]] = (),
                  history: Iterable[dict[str, float]] = ()) -> str:  # fmt: skip
    """A finished child run of `parent_id`: params, finite metrics, (path, artifact folder) files
    and folders; `history`, one dict per epoch ("epoch" the step), as metric curves."""
    run = client.create_run(experiment_id, run_name=run_name, tags={PARENT_RUN_TAG: parent_id, **tags})
    run_id = run.info.run_id
    for k, v in params.items():
        client.log_param(run_id, k, param_value(v))
    for k, v in finite_metrics(metrics).items():
        client.log_metric(run_id, k, v)
    now = int(time.time() * 1000)
    curves = [Metric(k, v, now, int(epoch.get("epoch", i)))
              for i, epoch in enumerate(history) for k, v in _epoch_metrics(epoch, "").items()]  # fmt: skip
    for i in range(0, len(curves), MAX_METRICS_PER_BATCH):
        client.log_batch(run_id, metrics=curves[i : i + MAX_METRICS_PER_BATCH])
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


def running_runs(client: MlflowClient, experiment_ids: list[str]) -> list[Run]:
    runs, token = [], None
    while True:
        page = client.search_runs(experiment_ids, f"attributes.status = '{RUNNING}'", max_results=1000,
                                  page_token=token)  # fmt: skip
        runs += page
        token = page.token
        if not token:
            return runs


def with_running_children(running: list[Run], run_ids: set[str]) -> set[str]:
    """`run_ids` and every RUNNING run nested (at any depth) under them."""
    found = set(run_ids)
    while True:
        more = {r.info.run_id for r in running if r.data.tags.get(PARENT_RUN_TAG) in found} - found
        if not more:
            return found
        found |= more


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
    running = running_runs(client, sorted({r.experiment_id for r in roots}))
    to_end = with_running_children(running, {r.run_id for r in roots}) & {r.info.run_id for r in running}
    for run_id in sorted(to_end):
        client.set_terminated(run_id, status)
    return sorted(active | to_end)
