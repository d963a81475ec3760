"""Metrics as MLflow, JSON and Markdown take them. A NaN metric means "not measured" (no play
mode reached, one seed and so no interval): MLflow gets no value for it, JSON gets null."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence


def finite_metrics(metrics: Mapping[str, float | None]) -> dict[str, float]:
    """The measured, finite metrics only, as floats (what MLflow can log)."""
    return {k: float(v) for k, v in metrics.items() if v is not None and math.isfinite(float(v))}


def json_metrics(metrics: Mapping[str, float | None]) -> dict[str, float | None]:
    """Every metric, NaN as None (JSON has no NaN)."""
    return {k: (None if v is None or math.isnan(float(v)) else v) for k, v in metrics.items()}


def markdown_rows(header: Sequence[str], rows: Iterable[Sequence[object]]) -> str:
    """A GitHub Markdown table of already formatted cells (no trailing newline). Written here,
    not with pandas' `to_markdown`, which needs `tabulate` for these few lines."""
    lines = ["| " + " | ".join(map(str, header)) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(map(str, row)) + " |" for row in rows]
    return "\n".join(lines)
