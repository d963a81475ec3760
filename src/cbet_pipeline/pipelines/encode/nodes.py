"""Nodes of the `encode` pipeline: parameters in, library calls, outputs for the catalog."""

from __future__ import annotations

import logging
import time
from typing import Any

import pyarrow as pa

from cbet_pipeline.data.foreign import ForeignSource
from cbet_pipeline.data.tables import PlayTables
from cbet_pipeline.encoders.byol import BYOLConfig, BYOLTrainConfig
from cbet_pipeline.encoders.diagnostic import DiagnosticConfig, plot_diagnostic
from cbet_pipeline.encoders.features import FeatureMaps, VisualEncoder, VisualObservationConfig, embed_steps
from cbet_pipeline.encoders.fit import diagnose_features, fit_visual_encoder, plot_byol_history
from cbet_pipeline.envs.task import DatasetDescription
from cbet_pipeline.pipelines import config_from_params, mlflow_metrics
from cbet_pipeline.recording import RecordingSet
from cbet_pipeline.tracking.runs import log_epoch_metrics

log = logging.getLogger(__name__)


def observation_config(task: DatasetDescription, params: dict[str, Any]) -> VisualObservationConfig:
    """The encoders' view of an observation: the dataset's cameras and proprioception unless
    the parameters name others (`cameras`, `proprio_indices`, `proprio_encoding`)."""
    cameras = params.get("cameras") or task.cameras
    proprio = params.get("proprio_indices") or task.proprio_dims
    return VisualObservationConfig(
        cameras=tuple(cameras), proprio_indices=tuple(proprio),
        proprio_repeat=int(params["proprio_repeat"]), embed_batch_size=int(params.get("embed_batch_size", 256)),
        map_stage=params.get("map_stage"), proprio_encoding=params.get("proprio_encoding") or task.proprio_encoding,
    )  # fmt: skip


def fit_encoders(
    task: DatasetDescription,
    tables: PlayTables,
    recordings: RecordingSet | ForeignSource,
    params: dict[str, Any],
):
    encoder, history, metrics = fit_visual_encoder(
        tables.steps, tables.episodes, recordings.root, observation_config(task, params),
        config_from_params(BYOLConfig, params["byol"]), config_from_params(BYOLTrainConfig, params["training"]),
        max_frames=int(params["max_frames"]), weights_path=params.get("weights_path"),
        on_record=lambda camera, r: log_epoch_metrics(r["step"], {"byol_loss": r["byol_loss"]}, f"{camera}."),
    )  # fmt: skip
    return encoder, history, plot_byol_history(history), metrics


def embed_all_steps(
    tables: PlayTables, recordings: RecordingSet | ForeignSource, encoder: VisualEncoder, fit_metrics: dict
):
    steps = tables.steps
    t0 = time.perf_counter()
    features, maps = embed_steps(steps, recordings.root, encoder)
    wall = time.perf_counter() - t0
    metrics = {**fit_metrics, "embed_images_per_s": steps.num_rows * len(encoder.cameras) / wall,
               "embed_wall_s": wall, "frames": float(steps.num_rows),
               "feature_maps_mb": maps.nbytes() / 2**20}  # fmt: skip
    log.info(
        "embedded %d frames x %d cameras at %.0f images/s (decoding included)",
        steps.num_rows,
        len(encoder.cameras),
        metrics["embed_images_per_s"],
    )
    return features, maps, metrics


def diagnose(
    task: DatasetDescription, features: pa.Table, feature_maps: FeatureMaps, tables: PlayTables,
    encode_metrics: dict, params: dict[str, Any],
):  # fmt: skip
    config = config_from_params(DiagnosticConfig, params["diagnostic"])
    results = diagnose_features(task, features, tables.steps, tables.episodes, observation_config(task, params).cameras, config,
                                feature_maps)  # fmt: skip
    for name, r in results.items():
        log.info(
            "diagnostic %s: nearest neighbours agree %.3f (in-target %.3f, positions %.3f); random %.3f",
            name,
            r["nn_agreement"],
            r["nn_in_target_agreement"],
            r["nn_position_agreement"],
            r["random_agreement"],
        )
    flat = {
        f"diagnostic.{name.replace(' ', '_')}.{k}": v for name, r in results.items() for k, v in r.items()
    }
    metrics = {**encode_metrics, **flat}
    return metrics, mlflow_metrics(metrics), plot_diagnostic(results, config.position_tolerance)
