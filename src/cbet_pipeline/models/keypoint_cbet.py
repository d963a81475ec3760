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
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

import torch
import torch.nn as nn

from cbet_pipeline.models.cbet import CBeT, CBeTConfig
from cbet_pipeline.models.keypoints import SpatialSoftmax, pretrain_by_reconstruction

KEYPOINT_CENTER, KEYPOINT_SCALE = 0.5, 0.25


@dataclass
class KeypointCBeTConfig(CBeTConfig):
    cameras: list[str] = field(default_factory=list)
    map_shape: list[int] = field(default_factory=list)  # [C, H, W] of each camera's cached feature map
    keypoints: int = 32  # K per camera
    low_dim: int = 0  # proprio numbers after the keypoints in every token
    head_precision: str = "float32"  # "bfloat16": the heads' 1x1 convolutions in bf16 (see SpatialSoftmax)

    def __post_init__(self) -> None:
        super().__post_init__()
        if not self.cameras:
            raise ValueError("a keypoint C-BeT needs at least one camera")
        if len(self.map_shape) != 3 or min(self.map_shape) <= 0:
            raise ValueError(f"map_shape must be [C, H, W], got {self.map_shape}")
        if self.keypoints <= 0 or self.low_dim < 0:
            raise ValueError(f"keypoints must be > 0 and low_dim >= 0, got {self.keypoints}, {self.low_dim}")
        expected = self.keypoint_dim + self.low_dim
        if self.obs_dim != expected:
            raise ValueError(
                f"obs_dim {self.obs_dim} must be {len(self.cameras)} cameras x 2 x {self.keypoints} keypoints "
                f"+ {self.low_dim} proprio = {expected}"
            )

    @property
    def keypoint_dim(self) -> int:
        return 2 * self.keypoints * len(self.cameras)

    @classmethod
    def for_maps(cls, cameras: list[str], map_shape: list[int], low_dim: int, action_dim: int, **params) -> KeypointCBeTConfig:
        """The config of a model on these cameras' maps and `low_dim` proprio numbers."""
        keypoints = int(params.pop("keypoints", cls.keypoints))
        obs_dim = 2 * keypoints * len(cameras) + low_dim
        return cls(obs_dim=obs_dim, action_dim=action_dim, cameras=list(cameras), map_shape=list(map_shape),
                   keypoints=keypoints, low_dim=low_dim, **params)  # fmt: skip


class KeypointCBeT(CBeT):
    """A `CBeT` trunk whose observation and goal tokens come from per-camera keypoint heads."""

    def __init__(self, config: KeypointCBeTConfig):
        super().__init__(config)
        channels, height, width = config.map_shape
        self.keypoint_heads = nn.ModuleDict(
            {camera: SpatialSoftmax(channels, height, width, config.keypoints, precision=config.head_precision)
             for camera in config.cameras}  # fmt: skip
        )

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
            if tuple(m.shape[len(lead):]) != tuple(c.map_shape):
                raise ValueError(f"{camera} maps must be [..., {', '.join(map(str, c.map_shape))}], got {tuple(m.shape)}")
            points = self.keypoint_heads[camera](m.reshape(-1, *c.map_shape))  # float16 maps cast by the head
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
            goal=self.observation_features(batch.goal_maps, batch.goal) if batch.goal_maps is not None else batch.goal,
        )
        return super().losses(tokens, bin_centers)
