"""Nodes of the `export` pipeline: a dataset's tables, with its names, for the catalog's
Minari and LeRobot v3 writers (`datasets.foreign`)."""

from __future__ import annotations

from cbet_pipeline.data.foreign import TablesExport
from cbet_pipeline.data.tables import PlayTables
from cbet_pipeline.envs.task import DatasetDescription


def tables_for_export(task: DatasetDescription, tables: PlayTables) -> tuple[TablesExport, TablesExport]:
    export = TablesExport(tables.steps, tables.episodes, list(task.state_names), list(task.action_names))
    return export, export
