"""`compare`: every method x seed trained and evaluated on the same data and goals, one table."""

from cbet_pipeline.pipelines.compare.pipeline import METHODS, VISUAL_METHODS, create_pipeline

__all__ = ["METHODS", "VISUAL_METHODS", "create_pipeline"]
