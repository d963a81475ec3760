"""Tables on disk: ingest's steps + episodes as one Parquet unit, and the encode stage's features as
a memory-mapped Arrow file."""

from __future__ import annotations

from typing import Any

import pyarrow as pa
from kedro.io import DatasetError

from cbet_pipeline.data.tables import (
    MANIFEST_FILE,
    PlayTables,
    read_mapped_table,
    read_play_tables,
    write_mapped_table,
    write_play_tables,
)
from cbet_pipeline.datasets.base import PathDataset


class ParquetDataset(PathDataset):
    """Where a Parquet dataset lives, and how its files are written."""

    def __init__(
        self,
        path: str,
        row_group_size: int | None = None,
        compression: str = "zstd",
        metadata: dict[str, Any] | None = None,
    ):
        super().__init__(path, metadata)
        self._row_group_size = row_group_size
        self._compression = compression

    def _describe(self) -> dict[str, Any]:
        return {**super()._describe(), "row_group_size": self._row_group_size}


class PlayTablesDataset(ParquetDataset):
    """The folder ingest publishes: steps + episodes tables and the ingest report, as one unit."""

    def load(self) -> PlayTables:
        return read_play_tables(self._path)

    def save(self, data: PlayTables) -> None:
        if not isinstance(data, PlayTables):
            raise DatasetError(f"{self._path}: expected PlayTables, got {type(data).__name__}")
        write_play_tables(data, self._path, self._row_group_size, self._compression)

    def _exists(self) -> bool:
        return (self._path / MANIFEST_FILE).is_file()


class MappedArrowDataset(PathDataset):
    """A table as an uncompressed Arrow IPC file, memory-mapped on load: the encode stage's
    features, which may be far larger than memory, cost page cache only for the rows read."""

    path_key = "filepath"

    def __init__(self, filepath: str, metadata: dict[str, Any] | None = None):
        super().__init__(filepath, metadata)

    def load(self) -> pa.Table:
        return read_mapped_table(self._path)

    def save(self, data: pa.Table) -> None:
        if not isinstance(data, pa.Table):
            raise DatasetError(f"{self._path}: expected a pyarrow.Table, got {type(data).__name__}")
        write_mapped_table(data, self._path)

    def _exists(self) -> bool:
        return self._path.is_file()
