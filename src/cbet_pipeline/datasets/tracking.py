"""What a stage hands to MLflow, as catalog datasets: the nodes return values and these log
them, so no node makes an MLflow call (as kedro-mlflow's own artifact and metrics datasets).

Written here rather than with kedro-mlflow's `MlflowModelTrackingDataset`, which pickles the
model object: the policy is logged "from code" (`mlflow_policy_model.py`) beside its folder."""

from __future__ import annotations

import json
import logging
import tempfile
from pathlib import Path
from typing import Any

from kedro.io import AbstractDataset, DatasetError

from cbet_pipeline.datasets.base import PathDataset
from cbet_pipeline.files import write_text_atomic
from cbet_pipeline.policy.registration import PolicyRegistration
from cbet_pipeline.tracking.models import log_policy_model
from cbet_pipeline.tracking.runs import log_artifact_dir

log = logging.getLogger(__name__)


class PolicyRegistrationDataset(PathDataset):
    """Saving logs the policy to the active MLflow run as a model, registered under its name;
    what was registered (`model_uri`, `registered_model_name`) is kept as JSON at `filepath`."""

    path_key = "filepath"

    def __init__(self, filepath: str, metadata: dict[str, Any] | None = None):
        super().__init__(filepath, metadata)

    def save(self, data: PolicyRegistration) -> None:
        if not isinstance(data, PolicyRegistration):
            raise DatasetError(f"{self._path}: expected a PolicyRegistration, got {type(data).__name__}")
        with tempfile.TemporaryDirectory() as tmp:
            uri = log_policy_model(data.policy.save(Path(tmp) / "policy"), data.registered_model_name)
        log.info("policy logged to MLflow as %s", uri)
        record = {"model_uri": uri, "registered_model_name": data.registered_model_name}
        write_text_atomic(self._path, json.dumps(record, indent=2) + "\n")

    def load(self) -> dict:
        if not self._path.is_file():
            raise DatasetError(f"{self._path}: no model registration here (run the train stage)")
        return json.loads(self._path.read_text())

    def _exists(self) -> bool:
        return self._path.is_file()


class ArtifactFolderDataset(AbstractDataset[Path, None]):
    """Saving logs every file of the folder a node wrote (its rollout videos) into the active
    MLflow run under `artifact_path`. The folder stays where the node wrote it, for DVC."""

    def __init__(self, artifact_path: str, metadata: dict[str, Any] | None = None):
        self._artifact_path = artifact_path
        self.metadata = metadata

    def save(self, data: str | Path) -> None:
        if not isinstance(data, (str, Path)):
            raise DatasetError(
                f"artifacts {self._artifact_path!r}: expected a folder path, got {type(data).__name__}"
            )
        log_artifact_dir(data, self._artifact_path)

    def load(self) -> None:
        raise DatasetError(
            f"artifacts {self._artifact_path!r} are only logged to MLflow; read them from the run"
        )

    def _describe(self) -> dict[str, Any]:
        return {"artifact_path": self._artifact_path}
