"""Trained policies (state-based or visual), as folders written atomically."""

from __future__ import annotations

from cbet_pipeline.datasets.base import PathDataset
from cbet_pipeline.policy import Policy, VisualPolicy, load_policy


class PolicyDataset(PathDataset):
    """A trained policy folder (config.json + model.pt, or a visual policy with its encoders),
    written atomically."""

    def load(self) -> Policy | VisualPolicy:
        return load_policy(self._path)

    def save(self, data) -> None:
        data.save(self._path)

    def _exists(self) -> bool:
        return (self._path / "config.json").is_file() or (self._path / "visual_policy.json").is_file()
