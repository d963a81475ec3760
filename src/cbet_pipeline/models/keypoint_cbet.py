"""C-BeT that reads camera feature maps through spatial-softmax keypoint heads.

    maps {camera: [B, T, C, H, W]} --SpatialSoftmax per camera--> [B, T, 2K] each
    observation token = [keypoints(camera_1), ..., keypoints(camera_C), proprio]  -> C-BeT

The heads are trained jointly with the trunk through the policy loss, and goal frames pass
through the same heads, so the goal tokens live in the observation tokens' space. Keypoints
are normalised by the head itself ((x - 0.5) / 0.25: the (0, 1) image range to about ±2), so
the policy's normaliser leaves those dimensions as they are and standardises only proprio.

At acting time the heads run once per frame (`observation_features`) and the policy keeps a
history of the resulting tokens; in eval mode the heads are deterministic, so this is the
same as running them over the whole window.

With `trainable_stage: layer4` the cached maps are an earlier stage's (layer3) and each camera
gets its own copy of ResNet-18's last stage, fine-tuned with the policy at a low learning rate
(`stage_lr_scale`) before its head (issue 11, item 4): the closest to the end-to-end image
policies of the field that a frozen-feature cache allows. `map_shift` translates each cached
map by a random sub-cell amount while training, the cache's stand-in for random-shift crops.
Its BatchNorm statistics stay the encoder's (eval mode), so the stage is deterministic.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import torch
import torch.nn as nn
import torch.nn.functional as F
import torchvision

from cbet_pipeline.models.cbet import CBeT, CBeTConfig
from cbet_pipeline.models.keypoints import SpatialSoftmax, pretrain_by_reconstruction
from cbet_pipeline.precision import resolve_precision

KEYPOINT_CENTER, KEYPOINT_SCALE = 0.5, 0.25
# ResNet-18 stage: (the cached stage it reads, input channels, output channels); stride 2
TRAINABLE_STAGES = {"layer4": ("layer3", 256, 512)}


@dataclass
class KeypointCBeTConfig(CBeTConfig):
    cameras: list[str] = field(default_factory=list)
    map_shape: list[int] = field(default_factory=list)  # [C, H, W] of each camera's cached feature map
    keypoints: int = 32  # K per camera
    low_dim: int = 0  # proprio numbers after the keypoints in every token
    head_precision: str = "float32"  # "bfloat16": the heads' 1x1 convolutions in bf16 (see SpatialSoftmax)
    trainable_stage: str | None = None  # "layer4": a trainable last ResNet stage per camera reads layer3 maps
    stage_lr_scale: float = 0.01  # the trainable stage's learning rate over the policy's
    stage_precision: str = "float32"  # "bfloat16": the stage under bf16 autocast
    map_shift: float = 0.0  # training only: each input map translated by up to this many cells (bilinear)

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.cameras:
            raise ValueError("a keypoint C-BeT needs at least one camera")
        if len(self.map_shape) != 3 or min(self.map_shape) <= 0:
            raise ValueError(f"map_shape must be [C, H, W], got {self.map_shape}")
        if self.keypoints <= 0 or self.low_dim < 0:
            raise ValueError(f"keypoints must be > 0 and low_dim >= 0, got {self.keypoints}, {self.low_dim}")
        if self.trainable_stage is not None:
            if self.trainable_stage not in TRAINABLE_STAGES:
                raise ValueError(f"trainable_stage must be one of {sorted(TRAINABLE_STAGES)} or null, "
                                 f"got {self.trainable_stage!r}")  # fmt: skip
            _, channels, _ = TRAINABLE_STAGES[self.trainable_stage]
            if self.map_shape[0] != channels:
                raise ValueError(f"a trainable {self.trainable_stage} reads {channels}-channel maps, "
                                 f"got map_shape {self.map_shape}")  # fmt: skip
        self.stage_precision = resolve_precision(self.stage_precision, "stage_precision")  # saved resolved
        self.head_precision = resolve_precision(self.head_precision, "head_precision")
        if not (self.stage_lr_scale > 0 and self.map_shift >= 0):
            raise ValueError(
                f"stage_lr_scale must be > 0 and map_shift >= 0, got {self.stage_lr_scale}, {self.map_shift}"
            )
        expected = self.keypoint_dim + self.low_dim
        if self.obs_dim != expected:
            raise ValueError(
                f"obs_dim {self.obs_dim} must be {len(self.cameras)} cameras x 2 x {self.keypoints} keypoints "
                f"+ {self.low_dim} proprio = {expected}"
            )

    @property
    def keypoint_dim(self) -> int:
        return 2 * self.keypoints * len(self.cameras)

    @property
    def head_shape(self) -> list[int]:
        """[C, H, W] of the maps the keypoint heads read: the cached maps, or the trainable stage's output."""
        if self.trainable_stage is None:
            return list(self.map_shape)
        _, height, width = self.map_shape
        return [TRAINABLE_STAGES[self.trainable_stage][2], (height + 1) // 2, (width + 1) // 2]

    @classmethod
    def for_maps(
        cls, cameras: list[str], map_shape: list[int], low_dim: int, action_dim: int, **params
    ) -> KeypointCBeTConfig:
        """The config of a model on these cameras' maps and `low_dim` proprio numbers."""
        keypoints = int(params.pop("keypoints", cls.keypoints))
        obs_dim = 2 * keypoints * len(cameras) + low_dim
        return cls(obs_dim=obs_dim, action_dim=action_dim, cameras=list(cameras), map_shape=list(map_shape),
                   keypoints=keypoints, low_dim=low_dim, **params)  # fmt: skip


class KeypointCBeT(CBeT):
    """A `CBeT` trunk whose observation and goal tokens come from per-camera keypoint heads."""

    def __init__(self, config: KeypointCBeTConfig):
        super().__init__(config)
        channels, height, width = config.head_shape
        self.keypoint_heads = nn.ModuleDict(
            {
                camera: SpatialSoftmax(
                    channels, height, width, config.keypoints, precision=config.head_precision
                )
                for camera in config.cameras
            }  # fmt: skip
        )
        if config.trainable_stage is not None:  # weights from the camera's encoder: `load_stage_weights`
            self.stages = nn.ModuleDict(
                {
                    camera: getattr(torchvision.models.resnet18(weights=None), config.trainable_stage)
                    for camera in config.cameras
                }  # fmt: skip
            )

    def load_stage_weights(self, camera: str, state: dict[str, torch.Tensor]) -> None:
        """Start a camera's trainable stage from its encoder's weights of that stage."""
        self.stages[camera].load_state_dict(state)

    def train(self, mode: bool = True) -> KeypointCBeT:
        super().train(mode)
        for stage in getattr(self, "stages", {}).values():
            stage.eval()  # BatchNorm keeps the encoder's statistics: a policy batch is few, correlated frames
        return self

    def learning_rate_scale(self, name: str) -> float:
        """The optimiser's learning-rate factor of a parameter (see `make_optimizer`)."""
        return self.config.stage_lr_scale if name.startswith("stages.") else 1.0

    def _head_input(self, camera: str, maps: torch.Tensor) -> torch.Tensor:
        """[N, C, H, W] cached maps -> what the camera's head reads (through the trainable stage, if any)."""
        c = self.config
        if c.trainable_stage is None:
            return maps
        maps = maps.float()
        if self.training and c.map_shift > 0:
            maps = shifted_maps(maps, c.map_shift)
        with torch.autocast("cpu", dtype=torch.bfloat16, enabled=c.stage_precision == "bfloat16"):
            return self.stages[camera](maps).float()

    def observation_features(self, maps: dict[str, torch.Tensor], low: torch.Tensor) -> torch.Tensor:
        """maps {camera: [..., C, H, W]} and proprio [..., low_dim] -> tokens' inputs [..., obs_dim]."""
        c = self.config
        lead = low.shape[:-1]
        missing = [camera for camera in c.cameras if camera not in maps]
        if missing:
            raise ValueError(f"no feature maps for cameras {missing}; got {sorted(maps)}")
        parts = []
        for camera in c.cameras:
            m = maps[camera]
            if tuple(m.shape[len(lead) :]) != tuple(c.map_shape):
                raise ValueError(
                    f"{camera} maps must be [..., {', '.join(map(str, c.map_shape))}], got {tuple(m.shape)}"
                )
            head_input = self._head_input(camera, m.reshape(-1, *c.map_shape))
            points = self.keypoint_heads[camera](head_input)  # float16 maps cast by the head
            parts.append(((points - KEYPOINT_CENTER) / KEYPOINT_SCALE).reshape(*lead, -1))
        return torch.cat([*parts, low], dim=-1)

    def pretrain_heads(
        self, maps: dict[str, torch.Tensor], thumbnails: dict[str, torch.Tensor], steps: int,
        generator: torch.Generator | None = None,
    ) -> dict[str, list[float]]:  # fmt: skip
        """Each camera's head pretrained as a spatial autoencoder of that camera's frames
        (see `pretrain_by_reconstruction`): the policy loss alone does not teach the heads
        where the blocks are. Returns the reconstruction losses per camera."""
        return {camera: pretrain_by_reconstruction(self.keypoint_heads[camera], maps[camera], thumbnails[camera],
                                                   steps, generator=generator)
                for camera in self.config.cameras}  # fmt: skip

    def losses(self, batch, bin_centers: torch.Tensor) -> dict[str, torch.Tensor]:
        """The C-BeT objective, with keypoints computed from the batch's maps (gradients reach the heads)."""
        if batch.obs_maps is None:
            raise ValueError("a keypoint C-BeT trains on batches with feature maps (obs_maps)")
        tokens = dataclasses.replace(
            batch,
            obs=self.observation_features(batch.obs_maps, batch.obs),
            goal=self.observation_features(batch.goal_maps, batch.goal)
            if batch.goal_maps is not None
            else batch.goal,
        )
        return super().losses(tokens, bin_centers)


def shifted_maps(maps: torch.Tensor, max_shift: float) -> torch.Tensor:
    """Each [C, H, W] map of the batch translated by its own random (dx, dy), uniform in
    ±`max_shift` cells, bilinearly, edge values repeated: random-shift augmentation on a cache."""
    n, _, height, width = maps.shape
    shift = (torch.rand(n, 2, device=maps.device) * 2 - 1) * max_shift
    theta = torch.zeros(n, 2, 3, device=maps.device, dtype=maps.dtype)
    theta[:, 0, 0] = theta[:, 1, 1] = 1.0
    theta[:, 0, 2] = 2 * shift[:, 0] / width  # affine_grid's coordinates span [-1, 1]
    theta[:, 1, 2] = 2 * shift[:, 1] / height
    grid = F.affine_grid(theta, list(maps.shape), align_corners=False)
    return F.grid_sample(maps, grid, mode="bilinear", padding_mode="border", align_corners=False)
