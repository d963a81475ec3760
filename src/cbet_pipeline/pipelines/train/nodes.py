"""Nodes of the `train` pipeline: the training recipe from parameters, train, log.

`train` parameters are the recipe (`fitting.TrainingRecipe`) plus the registry name;
`train_visual` parameters are overrides of that recipe plus the visual chain's own keys."""

from __future__ import annotations

import logging
import tempfile
from pathlib import Path
from typing import Any

import pyarrow as pa
import torch

from cbet_pipeline.data.foreign import ForeignSource
from cbet_pipeline.data.tables import PlayTables
from cbet_pipeline.distributed import DistributedConfig, fit_recipe
from cbet_pipeline.encoders.features import FeatureMaps, VisualEncoder, observation_rows, proprio_matrix
from cbet_pipeline.encoders.fit import reconstruction_targets
from cbet_pipeline.envs.task import DatasetDescription
from cbet_pipeline.evaluation.readout import trained_keypoint_readout
from cbet_pipeline.fitting import TrainingRecipe, training_recipe, visual_training_recipe
from cbet_pipeline.models.bins import ActionBins
from cbet_pipeline.models.training import plot_history
from cbet_pipeline.pipelines import mlflow_metrics
from cbet_pipeline.policy import Policy, VisualPolicy
from cbet_pipeline.recording import RecordingSet
from cbet_pipeline.tracking import EpochMetricsLogger, log_policy_model

log = logging.getLogger(__name__)



def train_configs(params: dict[str, Any]) -> tuple[TrainingRecipe, DistributedConfig]:
    """The train stage's recipe and data-parallel config."""
    return training_recipe(params), DistributedConfig.from_params(params.get("distributed"))


def visual_train_configs(train_params: dict[str, Any], params: dict[str, Any],
                         encoder: VisualEncoder | None = None) -> tuple[TrainingRecipe, DistributedConfig]:  # fmt: skip
    """The visual chain's recipe (the train recipe with its overrides) and data-parallel config
    (its own `distributed` block, else the train stage's)."""
    distributed = DistributedConfig.from_params(params.get("distributed", train_params.get("distributed")))
    return visual_training_recipe(train_params, params, encoder), distributed


def train_policy(
    tables: PlayTables, action_bins: ActionBins, checkpoint: Path, params: dict[str, Any]
):
    """C-BeT on the state observations."""
    return _train(tables.steps, tables.episodes, action_bins, checkpoint, *train_configs(params))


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
    """C-BeT on the encoded camera frames + proprio; goals are encoded future frames.

    `architecture: keypoint_cbet` reads each camera's feature map through keypoint heads
    trained with the policy; `cbet` reads the pooled embeddings."""
    encoder = encoder.with_proprio_repeat(params.get("proprio_repeat"))  # the policy's own weighting of proprio
    recipe, distributed = visual_train_configs(train_params, params, encoder)
    seed = int(recipe.train_config().seed)
    maps, before_training = None, None
    if recipe.architecture == "keypoint_cbet":
        feature_maps.check_rows(tables.steps)
        missing = [c for c in encoder.cameras if c not in feature_maps.maps]
        if missing:
            raise ValueError(f"the feature maps have no cameras {missing}: set encode.map_stage and re-run encode")
        maps = {c: feature_maps.maps[c] for c in encoder.cameras}
        observations = proprio_matrix(features, tables.steps, encoder.config)
        if int(params.get("head_pretraining_steps", 0)) > 0:
            before_training = _pretrain_heads(tables, recordings, feature_maps, encoder, params, seed)
    else:
        observations = observation_rows(features, tables.steps, encoder.config)  # read a batch at a time
    policy, history, plot, _, metrics = _train(
        tables.steps, tables.episodes, action_bins, checkpoint, recipe, distributed, observations, maps,
        before_training,
    )  # fmt: skip
    visual = VisualPolicy(policy, encoder)
    if visual.reads_maps:  # how precisely the trained heads' keypoints place the blocks
        errors = trained_keypoint_readout(task, visual, features, feature_maps, tables.steps, tables.episodes)
        metrics.update({f"keypoints.{name}.probe_block_xy_mae_m": v for name, v in errors.items()})
        log.info("trained keypoints place the blocks to %s mm",
                 ", ".join(f"{n} {1000 * v:.1f}" for n, v in errors.items()))  # fmt: skip
    return visual, history, plot, mlflow_metrics(metrics), metrics


def _pretrain_heads(tables, recordings, feature_maps, encoder, params, seed: int):
    """The hook that pretrains a keypoint model's heads as spatial autoencoders of the frames."""
    maps, thumbnails = reconstruction_targets(tables.steps, tables.episodes, recordings.root, feature_maps,
                                              encoder.cameras, seed=seed)  # fmt: skip
    steps = int(params["head_pretraining_steps"])

    def pretrain(model):
        generator = torch.Generator().manual_seed(seed)
        losses = model.pretrain_heads(maps, thumbnails, steps, generator)
        log.info("keypoint heads pretrained for %d steps: reconstruction loss %s", steps,
                 ", ".join(f"{c} {v[-1]:.5f}" for c, v in losses.items()))  # fmt: skip

    return pretrain


def _train(steps, episodes, bins, checkpoint, recipe: TrainingRecipe, distributed: DistributedConfig,
           observations=None, maps=None, before_training=None):  # fmt: skip
    fitted = fit_recipe(
        recipe, distributed, steps, episodes, bins.centers, checkpoint_path=checkpoint, observations=observations,
        maps=maps, before_training=before_training, on_epoch_end=EpochMetricsLogger.for_active_run("train."),
    )  # fmt: skip
    policy, result = fitted.policy, fitted.result
    log.info("%s with %d parameters; %d training windows over %d data-parallel process(es)", policy.architecture,
             sum(p.numel() for p in policy.model.parameters()), result.training_windows, result.world_size)  # fmt: skip
    if result.resumed_from_epoch:
        log.info("resumed from the checkpoint at epoch %d", result.resumed_from_epoch)
    final = result.history[-1] if result.history else {}
    metrics = {
        "samples_per_s": result.samples_per_s * result.world_size,  # all ranks together
        "wall_s": result.wall_s,
        "resumed_from_epoch": float(result.resumed_from_epoch),
        **{k: v for k, v in final.items() if k != "epoch"},
    }
    # timing lives here, not in the policy folder, whose bits repeat run to run
    return policy, result.history, plot_history(result.history), mlflow_metrics(metrics), metrics


def register_policy(policy: Policy | VisualPolicy, params: dict[str, Any]) -> dict:
    """Log the trained policy to MLflow as a model and register it under its name."""
    with tempfile.TemporaryDirectory() as tmp:
        model_dir = policy.save(Path(tmp) / "policy")
        uri = log_policy_model(model_dir, params.get("registered_model_name"))
    log.info("policy logged to MLflow as %s", uri)
    return {"model_uri": uri, "registered_model_name": params.get("registered_model_name")}
