"""Project hooks: kedro-mlflow's run of each `kedro run` ends as what happened to it.

kedro-mlflow opens a run before the pipeline and ends it after it (FINISHED) or on an
exception (FAILED). A signal gets neither: SIGTERM kills Python without cleanup and leaves
the run RUNNING for ever. These hooks tag the run with its host and process, end it KILLED
on SIGTERM, SIGINT or SIGHUP, and mark KILLED the runs this host's dead processes left
RUNNING. They also tag each run with the git commit of the code and the datasets (Kedro
namespaces) its nodes belong to, log the files the run reads as MLflow dataset inputs with
their DVC data versions, and give the experiment MLflow's model-training kind so the UI opens
on its runs table. The logic lives in `cbet_pipeline.tracking`; this is the wiring.
"""

from __future__ import annotations

import logging
from typing import Any

import mlflow
from kedro.framework.hooks import hook_impl
from kedro.pipeline import Pipeline
from mlflow.exceptions import MlflowException

from cbet_pipeline.tracking.lineage import data_inputs, dataset_tags, git_commit_tags, log_input_datasets
from cbet_pipeline.tracking.liveness import mark_stale_runs_killed, process_tags
from cbet_pipeline.tracking.runs import mark_model_training_experiment
from cbet_pipeline.tracking.signals import EndRunsOnSignal

log = logging.getLogger(__name__)


class MlflowRunHooks:
    def __init__(self) -> None:
        self._on_signal: EndRunsOnSignal | None = None

    # trylast: kedro-mlflow's before_pipeline_run must have started the run
    @hook_impl(trylast=True)
    def before_pipeline_run(self, run_params: dict[str, Any], pipeline: Pipeline, catalog: Any) -> None:
        run = mlflow.active_run()
        if run is None:
            return  # tracking is off for this pipeline
        try:
            mlflow.set_tags(
                {
                    **process_tags(),
                    **git_commit_tags(),
                    **dataset_tags(node.namespace for node in pipeline.nodes),
                }
            )
            mark_model_training_experiment(run.info.experiment_id)
            stage = "+".join(
                run_params.get("pipeline_names") or [run_params.get("pipeline_name") or "__default__"]
            )
            log_input_datasets(data_inputs(pipeline, catalog), context=stage)
        except MlflowException as err:  # bookkeeping must not stop the pipeline
            log.warning("could not tag the MLflow run and its experiment: %s", err)
        self._on_signal = EndRunsOnSignal(run_ids=[run.info.run_id]).install()
        try:
            stale = mark_stale_runs_killed(run.info.experiment_id)
        except MlflowException as err:
            log.warning("could not look for MLflow runs left RUNNING by dead processes: %s", err)
            return
        if stale:
            log.warning(
                "marked KILLED %d MLflow run(s) left RUNNING by dead processes: %s", len(stale), stale
            )

    # trylast: kedro-mlflow ends the run (after logging any model) before the handlers go
    @hook_impl(trylast=True)
    def after_pipeline_run(self) -> None:
        self._restore()

    @hook_impl(trylast=True)
    def on_pipeline_error(self) -> None:
        self._restore()  # kedro-mlflow has ended the run FAILED

    def _restore(self) -> None:
        if self._on_signal is not None:
            self._on_signal.restore()
            self._on_signal = None
