"""Nodes of the `train` pipeline: parse the stage's config, fit, log.

The stages' parameters are parsed in `config.py`; the fitting is `fitting`'s."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pyarrow as pa

from cbet_pipeline.data.foreign import ForeignSource
from cbet_pipeline.data.tables import PlayTables
from cbet_pipeline.encoders.features import FeatureMaps, VisualEncoder
from cbet_pipeline.envs.task import DatasetDescription
from cbet_pipeline.fitting import FittedPolicy, fit_visual_policy
from cbet_pipeline.models.bins import ActionBins
from cbet_pipeline.models.plots import plot_history
from cbet_pipeline.pipelines import mlflow_metrics
from cbet_pipeline.pipelines.train.config import TrainStageConfig, VisualTrainStageConfig
from cbet_pipeline.policy import Policy, VisualPolicy
from cbet_pipeline.policy.registration import PolicyRegistration
from cbet_pipeline.recording import RecordingSet
from cbet_pipeline.tracking.runs import EpochMetricsLogger


def train_policy(task: DatasetDescription, tables: PlayTables, action_bins: ActionBins, checkpoint: Path,
                 params: dict[str, Any]):  # fmt: skip
    """C-BeT on the state observations."""
    config = TrainStageConfig.from_params(params)
    fitted = config.recipe.for_dataset(task).fit(tables.steps, tables.episodes, action_bins.centers, distributed=config.distributed,
                               checkpoint_path=checkpoint, on_epoch_end=EpochMetricsLogger.for_active_run("train."))  # fmt: skip
    return _outputs(fitted)


def train_visual_policy(
    task: DatasetDescription,
    tables: PlayTables,
    recordings: RecordingSet | ForeignSource,
    features: pa.Table,
    feature_maps: FeatureMaps,
    encoder: VisualEncoder,
    action_bins: ActionBins,
    checkpoint: Path,
    train_params: dict[str, Any],
    params: dict[str, Any],
):
    """C-BeT on the encoded camera frames + proprio; goals are encoded future frames."""
    config = VisualTrainStageConfig.from_params(train_params, params)
    encoder, recipe = config.for_encoder(encoder)
    fitted = fit_visual_policy(
        recipe, task, tables.steps, tables.episodes, action_bins.centers, features, feature_maps,
        encoder, recordings.root, distributed=config.distributed, head_pretraining_steps=config.head_pretraining_steps,
        checkpoint_path=checkpoint, on_epoch_end=EpochMetricsLogger.for_active_run("train."),
    )  # fmt: skip
    return _outputs(fitted)


def _outputs(fitted: FittedPolicy):
    """The policy, its history, loss plot and metrics (for MLflow and for DVC)."""
    metrics = fitted.metrics()
    history = fitted.result.history
    return fitted.policy, history, plot_history(history), mlflow_metrics(metrics), metrics


def register_policy(policy: Policy | VisualPolicy, params: dict[str, Any]) -> PolicyRegistration:
    """The trained policy under the stage's model name; the catalog's dataset logs and registers it."""
    return PolicyRegistration(policy, params.get("registered_model_name"))
