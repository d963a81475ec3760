"""Kedro datasets for the project's own on-disk formats (each writes atomically), and the
dataset description each namespace's stages read."""

from __future__ import annotations

import shutil
import uuid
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
from cbet_pipeline.encoders.features import FeatureMaps, VisualEncoder
from cbet_pipeline.envs.registry import dataset_description
from cbet_pipeline.envs.task import DatasetDescription
from cbet_pipeline.policy import Policy, VisualPolicy, load_policy
from cbet_pipeline.recording import RecordingSet


class DatasetDescriptionDataset(AbstractDataset[DatasetDescription, DatasetDescription]):
    """The registered description of dataset `name` (read only): the stages' one view of the
    simulator, its dimensions and its scoring rules."""

    def __init__(self, name: str, metadata: dict[str, Any] | None = None):
        self._name = name
        self.metadata = metadata

    def load(self) -> DatasetDescription:
        try:
            return dataset_description(self._name)
        except KeyError as err:
            raise DatasetError(str(err.args[0])) from err

    def save(self, data: DatasetDescription) -> None:
        raise DatasetError(f"the description of {self._name!r} is code (envs.registry), not data: it is not saved")

    def _describe(self) -> dict[str, Any]:
        return {"name": self._name}


class RecordingsDataset(AbstractDataset[RecordingSet, RecordingSet]):
    """A folder of raw episode folders.

    `save` takes a RecordingSet staged elsewhere (for example in a temporary folder) and
    moves it into place in one rename, so a failed collection never replaces good data.
    """

    def __init__(self, path: str, metadata: dict[str, Any] | None = None):
        self._path = Path(path)
        self.metadata = metadata

    def load(self) -> RecordingSet:
        if not self._path.is_dir():
            raise DatasetError(f"{self._path}: no raw recordings here (run the collect pipeline)")
        return RecordingSet(self._path)

    def save(self, data: RecordingSet) -> None:
        staged = Path(data.root)
        if staged.resolve() == self._path.resolve():
            return
        parent = self._path.parent
        parent.mkdir(parents=True, exist_ok=True)
        tag = uuid.uuid4().hex[:8]
        incoming = parent / f".tmp-{self._path.name}-{tag}"
        old = parent / f".old-{self._path.name}-{tag}"
        try:
            shutil.move(str(staged), str(incoming))  # a copy when staged on another filesystem
            if self._path.exists():
                self._path.rename(old)
            incoming.rename(self._path)
        except BaseException:
            if old.exists() and not self._path.exists():
                old.rename(self._path)
            shutil.rmtree(incoming, ignore_errors=True)
            raise
        shutil.rmtree(old, ignore_errors=True)

    def _exists(self) -> bool:
        return self._path.is_dir()

    def _describe(self) -> dict[str, Any]:
        return {"path": str(self._path)}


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


class PolicyDataset(AbstractDataset[Policy | VisualPolicy, Policy | VisualPolicy]):
    """A trained policy folder (config.json + model.pt, or a visual policy with its encoders),
    written atomically."""

    def __init__(self, path: str, metadata: dict[str, Any] | None = None):
        self._path = Path(path)
        self.metadata = metadata

    def load(self) -> Policy | VisualPolicy:
        return load_policy(self._path)

    def save(self, data) -> None:
        data.save(self._path)

    def _exists(self) -> bool:
        return (self._path / "config.json").is_file() or (self._path / "visual_policy.json").is_file()

    def _describe(self) -> dict[str, Any]:
        return {"path": str(self._path)}


class VisualEncoderDataset(AbstractDataset[VisualEncoder, VisualEncoder]):
    """The camera encoders of the encode stage: one folder per camera beside the observation config."""

    def __init__(self, path: str, metadata: dict[str, Any] | None = None):
        self._path = Path(path)
        self.metadata = metadata

    def load(self) -> VisualEncoder:
        if not self._path.is_dir():
            raise DatasetError(f"{self._path}: no camera encoders here (run the encode pipeline)")
        return VisualEncoder.load(self._path)

    def save(self, data) -> None:
        data.save(self._path)

    def _exists(self) -> bool:
        return (self._path / "visual_observation.json").is_file()

    def _describe(self) -> dict[str, Any]:
        return {"path": str(self._path)}


class LocalPathDataset(AbstractDataset[Path, None]):
    """Hands a node a path that the library writes itself: the training loop's resumable
    checkpoint, the folder of rollout videos. The path may not exist yet."""

    def __init__(self, filepath: str, metadata: dict[str, Any] | None = None):
        self._filepath = Path(filepath)
        self.metadata = metadata

    def load(self) -> Path:
        self._filepath.parent.mkdir(parents=True, exist_ok=True)
        return self._filepath

    def save(self, data) -> None:
        raise DatasetError(f"{self._filepath} is written by the library code that was given its path")

    def _exists(self) -> bool:
        return True

    def _describe(self) -> dict[str, Any]:
        return {"filepath": str(self._filepath)}


class FeatureMapsDataset(AbstractDataset[FeatureMaps, FeatureMaps]):
    """The encode stage's per-camera feature maps: a folder of .npy files and a manifest,
    checked on load and replaced atomically on save."""

    def __init__(self, path: str, metadata: dict[str, Any] | None = None):
        self._path = Path(path)
        self.metadata = metadata

    def load(self) -> FeatureMaps:
        return FeatureMaps.load(self._path)

    def save(self, data: FeatureMaps) -> None:
        data.save(self._path)

    def _exists(self) -> bool:
        return self._path.is_dir()

    def _describe(self) -> dict[str, Any]:
        return {"path": str(self._path)}
