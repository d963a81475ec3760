"""Thin Kedro pipelines, one per stage; the helpers below are the only glue they share."""

from __future__ import annotations

import math

from cbet_pipeline.configs import config_from_params

__all__ = ["config_from_params", "mlflow_metrics"]


def mlflow_metrics(metrics: dict[str, float]) -> dict[str, dict[str, float]]:
    """Metrics in the form MlflowMetricsHistoryDataset logs (step 0); NaN is left out."""
    return {k: {"value": float(v), "step": 0} for k, v in metrics.items() if not math.isnan(float(v))}

