"""The `train` and `train_visual` stages' parameters, parsed once into typed configs.

`train` (parameters_train.yml) is a training recipe (`fitting.TrainingRecipe`) plus the
stage's own keys; `train_visual` (parameters_train_visual.yml) is overrides of that recipe
plus the visual chain's own keys. The nodes, the parameter check and the comparison all
parse them here, so the stage's keys are known in one place and the library below never
sees them."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

from cbet_pipeline.configs import is_int
from cbet_pipeline.distributed import DistributedConfig
from cbet_pipeline.encoders.features import VisualEncoder
from cbet_pipeline.fitting import TrainingRecipe


def _split(params: dict[str, Any], own_keys: tuple[str, ...]) -> tuple[dict[str, Any], dict[str, Any]]:
    """(the recipe's part, the stage's own keys) of a stage's parameters."""
    return ({k: v for k, v in params.items() if k not in own_keys},
            {k: v for k, v in params.items() if k in own_keys})  # fmt: skip


@dataclass(frozen=True)
class TrainStageConfig:
    """The train stage: how the policy is trained, on how many processes, under which name."""

    recipe: TrainingRecipe
    distributed: DistributedConfig = DistributedConfig()
    registered_model_name: str | None = None

    OWN_KEYS: ClassVar[tuple[str, ...]] = ("registered_model_name", "distributed")

    @classmethod
    def from_params(cls, params: dict[str, Any]) -> TrainStageConfig:
        recipe, own = _split(params, cls.OWN_KEYS)
        return cls(TrainingRecipe.from_params(recipe), DistributedConfig.from_params(own.get("distributed")),
                   own.get("registered_model_name"))  # fmt: skip


@dataclass(frozen=True)
class VisualTrainStageConfig:
    """The train_visual stage: the train recipe with its overrides, and how the policy weighs
    the proprio numbers the encode stage put beside the camera embeddings."""

    recipe: TrainingRecipe
    distributed: DistributedConfig = DistributedConfig()
    registered_model_name: str | None = None
    proprio_repeat: int | None = (
        None  # copies of each proprio number (0: camera only); None: the encode stage's
    )
    proprio_latest_only: bool = False  # proprio at the window's last step only (`CBeTConfig.latest_only`)
    head_pretraining_steps: int = 0  # keypoint_cbet: steps of pretraining its heads as spatial autoencoders

    OWN_KEYS: ClassVar[tuple[str, ...]] = ("registered_model_name", "proprio_repeat", "proprio_latest_only",
                                           "head_pretraining_steps", "distributed")  # fmt: skip

    def __post_init__(self) -> None:
        if not isinstance(self.proprio_latest_only, bool):
            raise ValueError(
                f"train_visual.proprio_latest_only: expected true or false, got {self.proprio_latest_only!r}"
            )
        if self.proprio_repeat is not None and not (is_int(self.proprio_repeat) and self.proprio_repeat >= 0):
            raise ValueError(
                f"train_visual.proprio_repeat: expected an integer >= 0, got {self.proprio_repeat!r}"
            )
        if not (is_int(self.head_pretraining_steps) and self.head_pretraining_steps >= 0):
            raise ValueError(f"train_visual.head_pretraining_steps: expected an integer >= 0, "
                             f"got {self.head_pretraining_steps!r}")  # fmt: skip

    @classmethod
    def from_params(cls, train_params: dict[str, Any], params: dict[str, Any]) -> VisualTrainStageConfig:
        """From the train stage's parameters and train_visual's; train_visual's own `distributed`
        block wins, else the train stage's."""
        train = TrainStageConfig.from_params(train_params)
        overrides, own = _split(params, cls.OWN_KEYS)
        distributed = (
            DistributedConfig.from_params(own["distributed"]) if "distributed" in own else train.distributed
        )
        return cls(
            recipe=train.recipe.overridden(overrides),
            distributed=distributed,
            registered_model_name=own.get("registered_model_name"),
            proprio_repeat=own.get("proprio_repeat"),
            proprio_latest_only=own.get("proprio_latest_only", False),
            head_pretraining_steps=own.get("head_pretraining_steps", 0),
        )

    def for_encoder(self, encoder: VisualEncoder) -> tuple[VisualEncoder, TrainingRecipe]:
        """(the encode stage's encoder with this stage's weighting of proprio, the recipe for the
        observations it lays out): with `proprio_latest_only`, the appended proprio numbers show
        at the window's last step only."""
        encoder = encoder.with_proprio_repeat(self.proprio_repeat)
        if not self.proprio_latest_only:
            return encoder, self.recipe
        if encoder.config.proprio_dim == 0:
            raise ValueError(
                "train_visual.proprio_latest_only needs proprio beside the embeddings (encode.proprio_indices)"
            )
        proprio = list(range(encoder.obs_dim - encoder.config.proprio_dim, encoder.obs_dim))
        return encoder, self.recipe.overridden({"model": {"latest_only": proprio}})
