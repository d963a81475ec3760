"""Raw recordings: a folder of episode folders, swapped in whole."""

from __future__ import annotations

import shutil
from pathlib import Path

from kedro.io import DatasetError

from cbet_pipeline.datasets.base import PathDataset
from cbet_pipeline.files import staged_directory
from cbet_pipeline.recording import RecordingSet


class RecordingsDataset(PathDataset):
    """A folder of raw episode folders.

    `save` takes a RecordingSet staged elsewhere (for example in a temporary folder) and
    publishes it with `files.staged_directory`, so a failed collection never replaces good data.
    """

    def load(self) -> RecordingSet:
        if not self._path.is_dir():
            raise DatasetError(f"{self._path}: no raw recordings here (run the collect pipeline)")
        return RecordingSet(self._path)

    def save(self, data: RecordingSet) -> None:
        staged = Path(data.root)
        if staged.resolve() == self._path.resolve():
            return
        with staged_directory(self._path) as stage:
            stage.rmdir()  # the recordings take the stage's place
            shutil.move(str(staged), str(stage))  # a copy when staged on another filesystem

    def _exists(self) -> bool:
        return self._path.is_dir()
