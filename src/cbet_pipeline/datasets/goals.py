"""Goal sets as the object evaluation uses, stored as the versioned goal-set JSON file."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from kedro.io import AbstractDataset, DatasetError

from cbet_pipeline.evaluation.goals import GoalSet


class GoalSetDataset(AbstractDataset[GoalSet, GoalSet]):
    """`GoalSet` <-> its JSON file (format checked on load, written atomically). The
    `_load`/`_save` names let kedro-mlflow's artifact wrapper log the file."""

    def __init__(self, filepath: str, metadata: dict[str, Any] | None = None):
        self._filepath = Path(filepath)
        self.metadata = metadata

    def _load(self) -> GoalSet:
        if not self._filepath.is_file():
            raise DatasetError(f"{self._filepath}: no goal set here (run the stage that selects it)")
        return GoalSet.load(self._filepath)

    def _save(self, data: GoalSet) -> None:
        if not isinstance(data, GoalSet):
            raise DatasetError(f"{self._filepath}: expected a GoalSet, got {type(data).__name__}")
        data.save(self._filepath)

    def _exists(self) -> bool:
        return self._filepath.is_file()

    def _describe(self) -> dict[str, Any]:
        return {"filepath": str(self._filepath)}
