"""Nodes of the `ingest` pipeline: validate raw recordings, build the Parquet tables."""

from __future__ import annotations

import logging
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from cbet_pipeline.data.foreign import ForeignSource
from cbet_pipeline.data.ingest import IngestConfig, ingest_imported, ingest_recordings
from cbet_pipeline.data.tables import PlayTables, column_width
from cbet_pipeline.envs.task import DatasetDescription
from cbet_pipeline.pipelines import config_from_params, mlflow_metrics
from cbet_pipeline.recording import RecordingSet

log = logging.getLogger(__name__)


def ingest_config(params: dict[str, Any], cameras: tuple[str, ...]) -> IngestConfig:
    """The ingest parameters; `required_cameras` unset (null) requires every camera the dataset has."""
    if params.get("required_cameras") is None:
        params = {**params, "required_cameras": list(cameras)}
    return config_from_params(IngestConfig, params)


def ingest_play_data(
    task: DatasetDescription, recordings: RecordingSet | ForeignSource, params: dict[str, Any]
) -> tuple[PlayTables, dict, dict]:
    """Everything is validated before anything is returned, so a bad episode writes nothing.
    `recordings` are our raw recordings, or episodes imported from another format (the
    catalog picks which), brought into the dataset's layout by its `import_episode`."""
    config = ingest_config(params, task.cameras)
    if isinstance(recordings, ForeignSource):
        result = ingest_imported(recordings.read().mapped(task.import_episode), config)
    else:
        result = ingest_recordings(recordings.root, config)
    task.check_recorded(
        column_width(result.steps, "state"), column_width(result.steps, "action"), str(recordings.root)
    )
    for bad in result.bad_episodes:
        log.warning("skipped bad episode %s: %s", bad["episode"], bad["problem"])
    metrics = result.metrics()
    log.info(
        "ingested %d episodes, %d frames at %.0f frames/s",
        metrics["episodes"],
        metrics["frames"],
        metrics["frames_per_s"],
    )
    report = {"bad_episodes": result.bad_episodes, "skipped": len(result.bad_episodes)}
    return PlayTables(result.steps, result.episodes, report), mlflow_metrics(metrics), metrics


def plot_play_data(task: DatasetDescription, tables: PlayTables):
    """The dataset's own figure of its play; a blank note for a dataset without one."""
    if task.plot_play is not None:
        return task.plot_play(tables.steps, tables.episodes)
    figure = plt.figure(figsize=(4, 1.5))
    figure.text(0.5, 0.5, f"{task.name}: no play figure", ha="center", va="center")
    return figure
