from cbet_pipeline.pipelines.bins.pipeline import create_pipeline

__all__ = ["create_pipeline"]
