"""The project's pipelines: one per stage, and `__default__` running them in order."""

from kedro.pipeline import Pipeline

from cbet_pipeline.pipelines import collect, ingest


def register_pipelines() -> dict[str, Pipeline]:
    pipelines = {
        "collect": collect.create_pipeline(),
        "ingest": ingest.create_pipeline(),
    }
    pipelines["data"] = pipelines["collect"] + pipelines["ingest"]
    pipelines["__default__"] = pipelines["data"]
    return pipelines
