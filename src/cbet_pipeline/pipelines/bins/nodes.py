"""Nodes of the `bins` pipeline: k-means on the training split's actions."""

from __future__ import annotations

from typing import Any

from cbet_pipeline.data.tables import PlayTables
from cbet_pipeline.data.windows import split_arrays
from cbet_pipeline.models.bins import fit_action_bins, plot_action_bins
from cbet_pipeline.pipelines import mlflow_metrics


def fit_bins(tables: PlayTables, params: dict[str, Any]):
    actions = split_arrays(tables.steps, tables.episodes, "train")["actions"]  # validation actions never enter
    bins = fit_action_bins(actions, k=params["k"], seed=params["seed"], n_init=params["n_init"],
                           mirror_dims=tuple(params.get("mirror_dims") or ()))  # fmt: skip
    metrics = {"k": bins.k, "train_actions": bins.n_actions, "inertia": bins.inertia}
    figure = plot_action_bins(actions, bins)
    return bins, bins, figure, mlflow_metrics(metrics)
