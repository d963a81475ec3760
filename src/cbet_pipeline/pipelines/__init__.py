"""Thin Kedro pipelines, one per stage; the helpers below are the only glue they share."""

from __future__ import annotations

import math
from typing import Any, TypeVar

T = TypeVar("T")


def config_from_params(cls: type[T], params: dict[str, Any], **extra: Any) -> T:
    """A library config dataclass from a parameters block (YAML lists become tuples)."""
    values = {k: tuple(v) if isinstance(v, list) else v for k, v in params.items()}
    return cls(**values, **extra)


def mlflow_metrics(metrics: dict[str, float]) -> dict[str, dict[str, float]]:
    """Metrics in the form MlflowMetricsHistoryDataset logs (step 0); NaN is left out."""
    return {k: {"value": float(v), "step": 0} for k, v in metrics.items() if not math.isnan(float(v))}
