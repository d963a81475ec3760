"""The project's pipelines: one per stage, and `__default__` running the state-based chain.

The visual chain (`encode` -> `train_visual` -> `evaluate_visual`, or `visual` for all three)
reuses the raw recordings, tables and action bins of the state-based chain.
"""

from kedro.pipeline import Pipeline

from cbet_pipeline.pipelines import bins, collect, encode, evaluate, ingest, train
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
    pipelines["data"] = pipelines["collect"] + pipelines["ingest"]
    pipelines["visual"] = pipelines["encode"] + pipelines["train_visual"] + pipelines["evaluate_visual"]
    pipelines["__default__"] = (
        pipelines["data"] + pipelines["bins"] + pipelines["train"] + pipelines["evaluate"]
    )
    return pipelines
