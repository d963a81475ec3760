"""The project's pipelines: one per stage, each run once per dataset as a Kedro namespace.

Every dataset of `envs.registry.DATASETS` gets the same modular pipelines under its name
(`blockpush.train_cbet` reads `blockpush.play_tables` and `params:blockpush.train`);
`kedro run --pipelines train` trains every dataset, `--namespaces blockpush` one of them.
A dataset without a simulator gets no collect, evaluate or compare stages; one without
cameras no visual chain. The visual chain (`encode` -> `train_visual` -> `evaluate_visual`,
or `visual`) and the comparison (`compare`) reuse the state-based chain's tables and bins.
"""

from __future__ import annotations

from collections.abc import Callable

from kedro.pipeline import Pipeline

from cbet_pipeline.envs.registry import DATASETS
from cbet_pipeline.envs.task import DatasetDescription
from cbet_pipeline.pipelines import bins, collect, compare, encode, evaluate, export, ingest, train
from cbet_pipeline.pipelines.compare.pipeline import (
    create_goals_pipeline,
    create_method_pipeline,
    create_summary_pipeline,
    create_visual_goals_pipeline,
    create_visual_method_pipeline,
    create_visual_summary_pipeline,
)
from cbet_pipeline.pipelines.evaluate.pipeline import create_visual_pipeline as create_evaluate_visual
from cbet_pipeline.pipelines.evaluate.pipeline import create_visual_scenes_pipeline
from cbet_pipeline.pipelines.train.pipeline import create_visual_pipeline as create_train_visual


def _rollouts(d: DatasetDescription) -> bool:
    return d.has_simulator


def _visual(d: DatasetDescription) -> bool:
    return bool(d.cameras)


def _visual_rollouts(d: DatasetDescription) -> bool:
    return d.has_simulator and bool(d.cameras)


def _visual_scenes(d: DatasetDescription) -> bool:
    return d.has_simulator and bool(d.cameras) and bool(d.require_simulator().env_options)


def _always(d: DatasetDescription) -> bool:
    return True


# stage -> (template, which datasets run it)
STAGES: dict[str, tuple[Callable[[], Pipeline], Callable[[DatasetDescription], bool]]] = {
    "collect": (collect.create_pipeline, _rollouts),
    "ingest": (ingest.create_pipeline, _always),
    "export": (export.create_pipeline, _always),
    "bins": (bins.create_pipeline, _always),
    "train": (train.create_pipeline, _always),
    "evaluate": (evaluate.create_pipeline, _rollouts),
    "encode": (encode.create_pipeline, _visual),
    "train_visual": (create_train_visual, _visual),
    "evaluate_visual": (create_evaluate_visual, _visual_rollouts),
    "evaluate_visual_scenes": (create_visual_scenes_pipeline, _visual_scenes),
    "compare_goals": (create_goals_pipeline, _rollouts),
    **{f"compare_{m}": ((lambda m=m: create_method_pipeline(m)), _rollouts) for m in compare.METHODS},
    "compare_summary": (create_summary_pipeline, _rollouts),
    "compare_visual_goals": (create_visual_goals_pipeline, _visual_rollouts),
    **{
        f"compare_visual_{m}": ((lambda m=m: create_visual_method_pipeline(m)), _visual_rollouts)
        for m in compare.VISUAL_METHODS
    },
    "compare_visual_summary": (create_visual_summary_pipeline, _visual_rollouts),
}


def stage_pipeline(stage: str, datasets: dict[str, DatasetDescription] | None = None) -> Pipeline:
    """`stage` once per dataset that runs it, each in the dataset's namespace."""
    template, runs = STAGES[stage]
    datasets = DATASETS if datasets is None else datasets
    parts = [Pipeline(template(), namespace=name) for name, d in datasets.items() if runs(d)]
    return sum(parts, Pipeline([]))


def register_pipelines() -> dict[str, Pipeline]:
    pipelines = {stage: stage_pipeline(stage) for stage in STAGES}
    pipelines["compare"] = sum(
        (
            pipelines[s]
            for s in ("compare_goals", *(f"compare_{m}" for m in compare.METHODS), "compare_summary")
        ),
        Pipeline([]),
    )
    pipelines["compare_visual"] = sum(
        (pipelines[s] for s in ("compare_visual_goals", *(f"compare_visual_{m}" for m in compare.VISUAL_METHODS),
                                "compare_visual_summary")),
        Pipeline([]),
    )  # fmt: skip
    pipelines["data"] = pipelines["collect"] + pipelines["ingest"]
    pipelines["visual"] = pipelines["encode"] + pipelines["train_visual"] + pipelines["evaluate_visual"]
    pipelines["__default__"] = (
        pipelines["data"] + pipelines["bins"] + pipelines["train"] + pipelines["evaluate"]
    )
    return pipelines
