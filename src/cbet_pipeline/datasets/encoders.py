"""The encode stage's camera encoders and per-frame feature maps."""

from __future__ import annotations

from kedro.io import DatasetError

from cbet_pipeline.datasets.base import PathDataset
from cbet_pipeline.encoders.features import FeatureMaps, VisualEncoder


class VisualEncoderDataset(PathDataset):
    """The camera encoders of the encode stage: one folder per camera beside the observation config."""

    def load(self) -> VisualEncoder:
        if not self._path.is_dir():
            raise DatasetError(f"{self._path}: no camera encoders here (run the encode pipeline)")
        return VisualEncoder.load(self._path)

    def save(self, data) -> None:
        data.save(self._path)

    def _exists(self) -> bool:
        return (self._path / "visual_observation.json").is_file()


class FeatureMapsDataset(PathDataset):
    """The encode stage's per-camera feature maps: a folder of .npy files and a manifest,
    checked on load and replaced atomically on save."""

    def load(self) -> FeatureMaps:
        return FeatureMaps.load(self._path)

    def save(self, data: FeatureMaps) -> None:
        data.save(self._path)

    def _exists(self) -> bool:
        return self._path.is_dir()
