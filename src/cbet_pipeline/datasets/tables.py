"""Parquet tables: one file as a pyarrow Table, or ingest's steps + episodes as one unit."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pyarrow as pa
from kedro.io import AbstractDataset, DatasetError

from cbet_pipeline.data.tables import (
    MANIFEST_FILE,
    PlayTables,
    read_play_tables,
    read_table,
    write_play_tables,
    write_table_atomic,
)


class ArrowParquetDataset(AbstractDataset[pa.Table, pa.Table]):
    """A Parquet file as a pyarrow Table (keeps fixed-size list columns as they are)."""

    def __init__(
        self,
        filepath: str,
        row_group_size: int | None = None,
        compression: str = "zstd",
        metadata: dict[str, Any] | None = None,
    ):
        self._filepath = Path(filepath)
        self._row_group_size = row_group_size
        self._compression = compression
        self.metadata = metadata

    def load(self) -> pa.Table:
        return read_table(self._filepath)

    def save(self, data: pa.Table) -> None:
        if not isinstance(data, pa.Table):
            raise DatasetError(f"{self._filepath}: expected a pyarrow.Table, got {type(data).__name__}")
        write_table_atomic(data, self._filepath, self._row_group_size, self._compression)

    def _exists(self) -> bool:
        return self._filepath.is_file()

    def _describe(self) -> dict[str, Any]:
        return {"filepath": str(self._filepath), "row_group_size": self._row_group_size}


class PlayTablesDataset(AbstractDataset[PlayTables, PlayTables]):
    """The folder ingest publishes: steps + episodes tables and the ingest report, as one unit."""

    def __init__(
        self,
        path: str,
        row_group_size: int | None = None,
        compression: str = "zstd",
        metadata: dict[str, Any] | None = None,
    ):
        self._path = Path(path)
        self._row_group_size = row_group_size
        self._compression = compression
        self.metadata = metadata

    def load(self) -> PlayTables:
        return read_play_tables(self._path)

    def save(self, data: PlayTables) -> None:
        if not isinstance(data, PlayTables):
            raise DatasetError(f"{self._path}: expected PlayTables, got {type(data).__name__}")
        write_play_tables(data, self._path, self._row_group_size, self._compression)

    def _exists(self) -> bool:
        return (self._path / MANIFEST_FILE).is_file()

    def _describe(self) -> dict[str, Any]:
        return {"path": str(self._path), "row_group_size": self._row_group_size}
