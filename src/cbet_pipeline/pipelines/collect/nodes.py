"""Nodes of the `collect` pipeline: the dataset's simulator records its scripted play."""

from __future__ import annotations

import logging
import tempfile
from pathlib import Path
from typing import Any

from cbet_pipeline.envs.task import DatasetDescription
from cbet_pipeline.pipelines import mlflow_metrics
from cbet_pipeline.recording import RecordingSet

log = logging.getLogger(__name__)


def collect_play_data(task: DatasetDescription, params: dict[str, Any]) -> tuple[RecordingSet, dict, dict]:
    """Record scripted play into a staging folder; the catalog moves it into place."""
    simulator = task.require_simulator()
    # the temporary folder itself is what the catalog moves into place: nothing is left behind
    staging = Path(tempfile.mkdtemp(prefix=f"cbet-collect-{task.name}-"))
    summary = simulator.collect(staging, params)
    metrics = summary.metrics()
    log.info("%s: %s", task.name, summary.describe())
    return RecordingSet(staging), mlflow_metrics(metrics), metrics
