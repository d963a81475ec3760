"""Nodes of the `bins` pipeline: k-means on the training split's actions."""

from __future__ import annotations

from typing import Any

from cbet_pipeline.data.tables import PlayTables
from cbet_pipeline.data.windows import split_arrays
from cbet_pipeline.models.bins import BinsConfig, fit_action_bins, plot_action_bins
from cbet_pipeline.pipelines import config_from_params, mlflow_metrics


def fit_bins(tables: PlayTables, params: dict[str, Any]):
    config = config_from_params(BinsConfig, params)
    # validation actions never enter
    actions = split_arrays(tables.steps, tables.episodes, "train")["actions"]
    bins = fit_action_bins(
        actions, k=config.k, seed=config.seed, n_init=config.n_init, mirror_dims=config.mirror_dims
    )
    metrics = {"k": bins.k, "train_actions": bins.n_actions, "inertia": bins.inertia}
    figure = plot_action_bins(actions, bins)
    return bins, bins, figure, mlflow_metrics(metrics)
