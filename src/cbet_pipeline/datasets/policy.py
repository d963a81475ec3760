"""Trained policies (state-based or visual), as folders written atomically."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from kedro.io import AbstractDataset

from cbet_pipeline.policy import Policy, VisualPolicy, load_policy


class PolicyDataset(AbstractDataset[Policy | VisualPolicy, Policy | VisualPolicy]):
    """A trained policy folder (config.json + model.pt, or a visual policy with its encoders),
    written atomically."""

    def __init__(self, path: str, metadata: dict[str, Any] | None = None):
        self._path = Path(path)
        self.metadata = metadata

    def load(self) -> Policy | VisualPolicy:
        return load_policy(self._path)

    def save(self, data) -> None:
        data.save(self._path)

    def _exists(self) -> bool:
        return (self._path / "config.json").is_file() or (self._path / "visual_policy.json").is_file()

    def _describe(self) -> dict[str, Any]:
        return {"path": str(self._path)}
