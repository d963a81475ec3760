"""What the project's Kedro datasets share: one path, and, for objects stored in one file,
their own `save(path)` / `load(path)` (which validate)."""

from __future__ import annotations

from pathlib import Path
from typing import Any, ClassVar

from kedro.io import AbstractDataset, DatasetError


class PathDataset(AbstractDataset):
    """A dataset at one path (a file or a folder); `_describe` names it for logs and MLflow."""

    path_key: ClassVar[str] = "path"

    def __init__(self, path: str, metadata: dict[str, Any] | None = None):
        self._path = Path(path)
        self.metadata = metadata

    def _describe(self) -> dict[str, Any]:
        return {self.path_key: str(self._path)}


class ObjectFileDataset(PathDataset):
    """An object stored in one file by its class's `load(path)` and its own `save(path)`. The
    `_load`/`_save` names (and `_filepath`) let kedro-mlflow's artifact wrapper log the file."""

    object_type: ClassVar[type]
    produced_by: ClassVar[str]  # the stage that writes it, named when the file is missing
    path_key: ClassVar[str] = "filepath"

    def __init__(self, filepath: str, metadata: dict[str, Any] | None = None):
        super().__init__(filepath, metadata)
        self._filepath = self._path

    def _load(self) -> Any:
        if not self._path.is_file():
            raise DatasetError(
                f"{self._path}: no {self.object_type.__name__} here (run the {self.produced_by} stage)"
            )
        return self.object_type.load(self._path)

    def _save(self, data: Any) -> None:
        if not isinstance(data, self.object_type):
            raise DatasetError(
                f"{self._path}: expected {self.object_type.__name__}, got {type(data).__name__}"
            )
        data.save(self._path)

    def _exists(self) -> bool:
        return self._path.is_file()
