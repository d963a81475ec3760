"""Each stage's modular pipeline run the Kedro way: a `SequentialRunner` on an in-memory
catalog, with the toy dataset of `tests.toy_dataset` (no simulator stage is faked: the toy
has its own). The stages run once for this package of tests, in order, each feeding the next."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import mlflow
import pytest
from kedro.framework.hooks import hook_impl
from kedro.framework.hooks.manager import _create_hook_manager
from kedro.io import AbstractDataset, DataCatalog, MemoryDataset
from kedro.pipeline import Pipeline
from kedro.runner import SequentialRunner

from cbet_pipeline.datasets.tracking import ArtifactFolderDataset, PolicyRegistrationDataset
from cbet_pipeline.pipelines import bins, collect, ingest, train
from tests.conftest import mlflow_tracking_uri
from tests.toy_dataset import TOY, toy_parameters


class _NodeOutputs:
    """Keeps what every node returned (the runner releases intermediate in-memory data)."""

    def __init__(self) -> None:
        self.outputs: dict[str, Any] = {}

    @hook_impl
    def after_node_run(self, outputs: dict[str, Any]) -> None:
        self.outputs.update(outputs)


def run_in_memory(
    pipeline: Pipeline, inputs: dict[str, Any], datasets: dict[str, AbstractDataset] | None = None
) -> dict[str, Any]:
    """Run `pipeline` with `inputs` as in-memory datasets, and the outputs named in `datasets`
    saved to those (the catalog's own types: what logs to MLflow); returns every node output's data."""
    missing = pipeline.inputs() - set(inputs)
    assert not missing, f"the test gives no {sorted(missing)}"
    catalog = DataCatalog({name: MemoryDataset(value, copy_mode="assign") for name, value in inputs.items()})
    for name in pipeline.all_outputs():
        catalog[name] = (datasets or {}).get(name) or MemoryDataset(copy_mode="assign")
    recorder = _NodeOutputs()
    hooks = _create_hook_manager()
    hooks.register(recorder)
    SequentialRunner().run(pipeline, catalog, hook_manager=hooks)
    return recorder.outputs


@pytest.fixture(scope="package")
def params() -> dict[str, Any]:
    return toy_parameters()


@pytest.fixture(scope="package")
def work(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("pipelines")


@pytest.fixture(scope="package", autouse=True)
def mlflow_store(work):
    """Nodes that log to MLflow (model registration, the comparison) write a real sqlite store
    here; a run another test left active in this process, and its store, are set aside first."""
    while mlflow.active_run() is not None:
        mlflow.end_run()
    with mlflow_tracking_uri(f"sqlite:///{work / 'mlflow.db'}"):
        yield
        while mlflow.active_run() is not None:
            mlflow.end_run()


@pytest.fixture(scope="package")
def collected(params) -> dict[str, Any]:
    return run_in_memory(
        collect.create_pipeline(), {"dataset_description": TOY, "params:collect": params["collect"]}
    )


@pytest.fixture(scope="package")
def ingested(collected, params) -> dict[str, Any]:
    inputs = {"dataset_description": TOY, "raw_recordings": collected["raw_recordings"],
              "params:ingest": params["ingest"]}  # fmt: skip
    return run_in_memory(ingest.create_pipeline(), inputs)


@pytest.fixture(scope="package")
def binned(ingested, params) -> dict[str, Any]:
    return run_in_memory(
        bins.create_pipeline(), {"play_tables": ingested["play_tables"], "params:bins": params["bins"]}
    )


@pytest.fixture(scope="package")
def trained(ingested, binned, params, work) -> dict[str, Any]:
    inputs = {"dataset_description": TOY, "play_tables": ingested["play_tables"], "action_bins": binned["action_bins"],
              "cbet_checkpoint": work / "checkpoints" / "cbet_last.pt", "params:train": params["train"]}  # fmt: skip
    registration = {
        "cbet_model_registration": PolicyRegistrationDataset(str(work / "cbet_model_registration.json"))
    }
    with mlflow.start_run(run_name="train"):  # as kedro-mlflow opens one per `kedro run`
        return run_in_memory(train.create_pipeline(), inputs, registration)


def logged_videos(name: str) -> dict[str, AbstractDataset]:
    """The catalog's dataset for a stage's `name` output: its folder logged to the active run."""
    return {name: ArtifactFolderDataset("videos")}
