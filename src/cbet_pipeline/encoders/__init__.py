"""Image encoders: BYOL self-supervised fine-tuning of a ResNet-18 per camera and the visual observation built from their embeddings."""

from cbet_pipeline.encoders.byol import (
    BYOL,
    EMBEDDING_DIM,
    BYOLConfig,
    BYOLTrainConfig,
    embed_frames,
    load_encoder,
    make_augmentation,
    resnet18_backbone,
    save_encoder,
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
    "load_encoder",
    "make_augmentation",
    "resnet18_backbone",
    "save_encoder",
    "target_momentum",
    "to_float_images",
    "train_byol",
    "two_views",
]
