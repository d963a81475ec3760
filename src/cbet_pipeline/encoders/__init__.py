"""Image encoders: BYOL self-supervised fine-tuning of a ResNet-18 per camera (work in progress, issue 4)."""

from cbet_pipeline.encoders.byol import (
    BYOL,
    EMBEDDING_DIM,
    BYOLConfig,
    BYOLTrainConfig,
    embed_frames,
    make_augmentation,
    resnet18_backbone,
    target_momentum,
    to_float_images,
    train_byol,
    two_views,
)

__all__ = [
    "BYOL",
    "EMBEDDING_DIM",
    "BYOLConfig",
    "BYOLTrainConfig",
    "embed_frames",
    "make_augmentation",
    "resnet18_backbone",
    "target_momentum",
    "to_float_images",
    "train_byol",
    "two_views",
]
