"""MLflow helpers shared by the stages: live per-epoch metrics and the policy as a model."""

from __future__ import annotations

import math
from pathlib import Path

import mlflow


def log_epoch_metrics(epoch: int, record: dict, prefix: str = "") -> None:
    """Per-epoch losses into the active run (kedro-mlflow opens one per `kedro run`)."""
    if mlflow.active_run() is None:
        return
    metrics = {f"{prefix}{k}": float(v) for k, v in record.items() if k != "epoch" and math.isfinite(float(v))}
    mlflow.log_metrics(metrics, step=epoch)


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
