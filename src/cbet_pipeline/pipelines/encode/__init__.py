"""`encode`: BYOL per camera on the play frames, every frame embedded, and the diagnostic."""

from cbet_pipeline.pipelines.encode.pipeline import create_pipeline

__all__ = ["create_pipeline"]
