"""Thin Kedro pipelines, one per stage; the helpers below are the only glue they share."""

from __future__ import annotations

from cbet_pipeline.configs import config_from_params
from cbet_pipeline.metrics import finite_metrics

__all__ = ["config_from_params", "mlflow_metrics"]


def mlflow_metrics(metrics: dict[str, float]) -> dict[str, dict[str, float]]:
    """Metrics in the form MlflowMetricsHistoryDataset logs (step 0); NaN is left out."""
    return {k: {"value": v, "step": 0} for k, v in finite_metrics(metrics).items()}
