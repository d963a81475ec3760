"""The dataset description each namespace's stages read (code, not data)."""

from __future__ import annotations

from typing import Any

from kedro.io import AbstractDataset, DatasetError

from cbet_pipeline.envs.registry import dataset_description
from cbet_pipeline.envs.task import DatasetDescription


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
        raise DatasetError(
            f"the description of {self._name!r} is code (envs.registry), not data: it is not saved"
        )

    def _describe(self) -> dict[str, Any]:
        return {"name": self._name}
