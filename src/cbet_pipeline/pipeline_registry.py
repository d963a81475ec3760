"""The project's pipelines: one per stage, and `__default__` running the state-based chain.

The visual chain (`encode` -> `train_visual` -> `evaluate_visual`, or `visual` for all three)
reuses the raw recordings, tables and action bins of the state-based chain, and so does the
comparison of methods (`compare`).
"""

from kedro.pipeline import Pipeline

from cbet_pipeline.pipelines import bins, collect, compare, encode, evaluate, ingest, train
from cbet_pipeline.pipelines.compare.pipeline import (
    create_goals_pipeline,
    create_method_pipeline,
    create_summary_pipeline,
)
from cbet_pipeline.pipelines.evaluate.pipeline import create_visual_pipeline as create_evaluate_visual
from cbet_pipeline.pipelines.train.pipeline import create_visual_pipeline as create_train_visual


def register_pipelines() -> dict[str, Pipeline]:
    pipelines = {
        "collect": collect.create_pipeline(),
        "ingest": ingest.create_pipeline(),
        "bins": bins.create_pipeline(),
        "train": train.create_pipeline(),
        "evaluate": evaluate.create_pipeline(),
        "encode": encode.create_pipeline(),
        "train_visual": create_train_visual(),
        "evaluate_visual": create_evaluate_visual(),
    }
    # The comparison (issue 5): `compare` runs it all; DVC runs it stage by stage.
    pipelines["compare"] = compare.create_pipeline()
    pipelines["compare_goals"] = create_goals_pipeline()
    for method in compare.METHODS:
        pipelines[f"compare_{method}"] = create_method_pipeline(method)
    pipelines["compare_summary"] = create_summary_pipeline()
    pipelines["data"] = pipelines["collect"] + pipelines["ingest"]
    pipelines["visual"] = pipelines["encode"] + pipelines["train_visual"] + pipelines["evaluate_visual"]
    pipelines["__default__"] = (
        pipelines["data"] + pipelines["bins"] + pipelines["train"] + pipelines["evaluate"]
    )
    return pipelines
