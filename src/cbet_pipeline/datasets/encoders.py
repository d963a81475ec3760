"""The encode stage's camera encoders and per-frame feature maps."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from kedro.io import AbstractDataset, DatasetError

from cbet_pipeline.encoders.features import FeatureMaps, VisualEncoder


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
