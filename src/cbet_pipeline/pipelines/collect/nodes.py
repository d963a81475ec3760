"""Nodes of the `collect` pipeline: unpack parameters, call the library."""

from __future__ import annotations

import logging
import tempfile
from pathlib import Path
from typing import Any

from cbet_pipeline.envs.blockpush.collect import CollectConfig, collect_play_dataset
from cbet_pipeline.envs.blockpush.play_agent import PlayAgentConfig
from cbet_pipeline.pipelines import config_from_params, mlflow_metrics
from cbet_pipeline.recording import RecordingSet

log = logging.getLogger(__name__)


def collect_config(params: dict[str, Any]) -> CollectConfig:
    agent = config_from_params(PlayAgentConfig, params.get("agent", {}))
    return config_from_params(CollectConfig, {k: v for k, v in params.items() if k != "agent"}, agent=agent)


def collect_play_data(params: dict[str, Any]) -> tuple[RecordingSet, dict, dict]:
    """Record scripted play into a staging folder; the catalog moves it into place."""
    config = collect_config(params)
    staging = Path(tempfile.mkdtemp(prefix="cbet-collect-")) / "recordings"
    summary = collect_play_dataset(staging, config)
    metrics = summary.metrics()
    log.info(
        "collected %d episodes, %d steps at %.0f steps/s (both cameras); push completion %.3f",
        summary.episodes, summary.steps, summary.steps_per_s, summary.push_completion,
    )
    return RecordingSet(staging), mlflow_metrics(metrics), metrics
