"""The datasets this project knows, by name: the one module that imports each simulator."""

from __future__ import annotations

from cbet_pipeline.envs.blockpush.description import BLOCKPUSH
from cbet_pipeline.envs.fork.description import FORK
from cbet_pipeline.envs.kitchen.description import KITCHEN, KITCHEN_VISUAL
from cbet_pipeline.envs.task import DatasetDescription

DATASETS: dict[str, DatasetDescription] = {d.name: d for d in (BLOCKPUSH, KITCHEN, FORK, KITCHEN_VISUAL)}


def dataset_description(name: str) -> DatasetDescription:
    """The description registered as `name`; a clear error lists the known ones."""
    try:
        return DATASETS[name]
    except KeyError:
        raise KeyError(f"unknown dataset {name!r}; known datasets: {sorted(DATASETS)}") from None


def register_dataset(description: DatasetDescription, replace: bool = False) -> DatasetDescription:
    """Add a dataset (another simulator, or recordings without one) under its name."""
    if description.name in DATASETS and not replace and DATASETS[description.name] is not description:
        raise ValueError(f"a dataset named {description.name!r} is already registered")
    DATASETS[description.name] = description
    return description
