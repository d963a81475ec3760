"""A path handed to library code that writes it itself."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from kedro.io import AbstractDataset, DatasetError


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
