"""A policy folder as an MLflow model, and MLflow URIs downloaded to local folders."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import mlflow
import mlflow.artifacts

# the pyfunc wrapper MLflow logs as code (no pickles); found by its module name, since it
# imports the policy package, which sits above this one
POLICY_MODEL_CODE = importlib.util.find_spec("cbet_pipeline.mlflow_policy_model").origin


def log_policy_model(model_dir: str | Path, registered_model_name: str | None) -> str | None:
    """Log the policy folder as an MLflow model in the active run and register it.

    Returns the model URI (`models:/<name>/<version>` when registered), or None without a run.
    """
    if mlflow.active_run() is None:
        return None
    info = mlflow.pyfunc.log_model(
        name="policy",
        python_model=POLICY_MODEL_CODE,  # from code: no pickles
        artifacts={"policy": str(model_dir)},
        registered_model_name=registered_model_name or None,
    )
    if registered_model_name and info.registered_model_version is not None:
        return f"models:/{registered_model_name}/{info.registered_model_version}"
    return info.model_uri


def is_mlflow_uri(source: str | Path) -> bool:
    """Whether `source` names MLflow artifacts (`runs:/`, `models:/`, a URL) rather than a path."""
    text = str(source)
    return "://" in text or text.startswith(("runs:/", "models:/"))


def download(uri: str) -> Path:
    """A local copy of the MLflow artifacts `uri` names."""
    return Path(mlflow.artifacts.download_artifacts(artifact_uri=uri))
