"""Raw recordings: a folder of episode folders, swapped in whole."""

from __future__ import annotations

import shutil
import uuid
from pathlib import Path

from kedro.io import DatasetError

from cbet_pipeline.datasets.base import PathDataset
from cbet_pipeline.recording import RecordingSet


class RecordingsDataset(PathDataset):
    """A folder of raw episode folders.

    `save` takes a RecordingSet staged elsewhere (for example in a temporary folder) and
    moves it into place in one rename, so a failed collection never replaces good data.
    """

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
