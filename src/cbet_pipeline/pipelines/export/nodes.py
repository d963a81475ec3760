"""Nodes of the `export` pipeline: a dataset's tables, with its names, for the catalog's
Minari and LeRobot v3 writers (`datasets.foreign`)."""

from __future__ import annotations

from cbet_pipeline.data.foreign import ForeignSource, TablesExport
from cbet_pipeline.data.tables import PlayTables
from cbet_pipeline.envs.task import DatasetDescription
from cbet_pipeline.recording import RecordingSet


def tables_for_export(task: DatasetDescription, tables: PlayTables,
                      recordings: RecordingSet | ForeignSource) -> tuple[TablesExport, TablesExport]:  # fmt: skip
    """The same export for both writers; the recordings' root is where the camera videos are."""
    export = TablesExport(tables.steps, tables.episodes, list(task.state_names), list(task.action_names),
                          raw_root=recordings.root)  # fmt: skip
    return export, export
