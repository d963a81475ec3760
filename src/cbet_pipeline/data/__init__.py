"""Parquet tables of play data: ingest, schemas, splits and frame references."""

from cbet_pipeline.data.frames import camera_columns, load_camera_frames
from cbet_pipeline.data.ingest import (
    IngestConfig,
    IngestResult,
    build_tables,
    ingest_imported,
    ingest_recordings,
)
from cbet_pipeline.data.tables import (
    TRAIN,
    VALIDATION,
    assign_split,
    column_to_numpy,
    fixed_size_list,
    read_table,
    write_table_atomic,
)

__all__ = [
    "TRAIN",
    "VALIDATION",
    "IngestConfig",
    "IngestResult",
    "assign_split",
    "build_tables",
    "camera_columns",
    "column_to_numpy",
    "fixed_size_list",
    "ingest_imported",
    "ingest_recordings",
    "load_camera_frames",
    "read_table",
    "write_table_atomic",
]
