"""The project's pipelines: one per stage, and `__default__` running them in order."""

from kedro.pipeline import Pipeline

from cbet_pipeline.pipelines import bins, collect, evaluate, ingest, train


def register_pipelines() -> dict[str, Pipeline]:
    pipelines = {
        "collect": collect.create_pipeline(),
        "ingest": ingest.create_pipeline(),
        "bins": bins.create_pipeline(),
        "train": train.create_pipeline(),
        "evaluate": evaluate.create_pipeline(),
    }
    pipelines["data"] = pipelines["collect"] + pipelines["ingest"]
    pipelines["__default__"] = (
        pipelines["data"] + pipelines["bins"] + pipelines["train"] + pipelines["evaluate"]
    )
    return pipelines
