"""Action bins as the object the stages use, stored as the bins stage's JSON file."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from kedro.io import AbstractDataset, DatasetError

from cbet_pipeline.models.bins import ActionBins


class ActionBinsDataset(AbstractDataset[ActionBins, ActionBins]):
    """`ActionBins` <-> `action_bins.json` (validated on load, written atomically). The
    `_load`/`_save` names let kedro-mlflow's artifact wrapper log the file."""

    def __init__(self, filepath: str, metadata: dict[str, Any] | None = None):
        self._filepath = Path(filepath)
        self.metadata = metadata

    def _load(self) -> ActionBins:
        if not self._filepath.is_file():
            raise DatasetError(f"{self._filepath}: no action bins here (run the bins pipeline)")
        return ActionBins.load(self._filepath)

    def _save(self, data: ActionBins) -> None:
        if not isinstance(data, ActionBins):
            raise DatasetError(f"{self._filepath}: expected ActionBins, got {type(data).__name__}")
        data.save(self._filepath)

    def _exists(self) -> bool:
        return self._filepath.is_file()

    def _describe(self) -> dict[str, Any]:
        return {"filepath": str(self._filepath)}
