"""Spatial-softmax keypoints (Levine et al. 2016; robomimic, Diffusion Policy): *where* a
feature map lights up, as K expected image coordinates, instead of global average pooling,
which keeps "what" and only weakly "where".

    maps [B, C, H, W] --1x1 conv--> [B, K, H, W] --softmax over H*W / temperature--> K
    distributions --expected (x, y)--> [B, 2K] in normalised image coordinates, (0, 1)

A cell's coordinate is its centre, ((j + 0.5) / W, (i + 0.5) / H): moving a single peak by k
cells moves its keypoint by k / W. The expectation is smooth, so keypoints can resolve
positions finer than a cell when neighbouring cells share the activation.
"""

from __future__ import annotations

import math

import torch
import torch.nn as nn
import torch.nn.functional as F

from cbet_pipeline.precision import resolve_precision


class SpatialSoftmax(nn.Module):
    """`precision="bfloat16"` runs the 1x1 convolution in bfloat16 (about 3x faster on CPUs with
    AMX / AVX512-BF16, where it is most of a visual training step); the softmax and the
    expectation stay in float32."""

    def __init__(self, channels: int, height: int, width: int, keypoints: int = 32, temperature: float = 1.0,
                 precision: str = "float32"):  # fmt: skip
        super().__init__()
        self.dtype = torch.bfloat16 if resolve_precision(precision) == "bfloat16" else torch.float32
        if min(channels, height, width, keypoints) <= 0:
            raise ValueError(f"channels, height, width and keypoints must be positive, got "
                             f"{(channels, height, width, keypoints)}")  # fmt: skip
        if not temperature > 0:
            raise ValueError(f"temperature must be > 0, got {temperature}")
        self.height, self.width, self.keypoints = height, width, keypoints
        self.project = nn.Conv2d(channels, keypoints, kernel_size=1)
        self.log_temperature = nn.Parameter(torch.tensor(math.log(temperature)))  # learnable
        ys, xs = torch.meshgrid(
            (torch.arange(height) + 0.5) / height, (torch.arange(width) + 0.5) / width, indexing="ij"
        )
        self.register_buffer("grid", torch.stack([xs.reshape(-1), ys.reshape(-1)], dim=1), persistent=False)

    @property
    def output_dim(self) -> int:
        return 2 * self.keypoints

    def attention(self, maps: torch.Tensor) -> torch.Tensor:
        """[B, C, H, W] -> [B, K, H * W]: each keypoint's distribution over the cells."""
        if maps.shape[-2:] != (self.height, self.width):
            raise ValueError(f"feature maps must be {self.height}x{self.width}, got {tuple(maps.shape[-2:])}")
        # the 1x1 convolution as one matrix product over channels: cells x channels @ channels x K
        cells = maps.to(self.dtype).flatten(2).transpose(1, 2)  # [B, H*W, C]
        weight = self.project.weight.view(self.keypoints, -1).to(self.dtype)
        # [B, K, H*W]
        logits = F.linear(cells, weight, self.project.bias.to(self.dtype)).float().transpose(1, 2)
        logits = logits / self.log_temperature.exp()
        # softmax written out: torch's CPU kernel is slow over a last dimension of a few cells
        weights = (logits - logits.amax(dim=-1, keepdim=True).detach()).exp()
        return weights / weights.sum(dim=-1, keepdim=True)

    def forward(self, maps: torch.Tensor) -> torch.Tensor:
        """[B, C, H, W] -> [B, 2K]: (x_1, y_1, ..., x_K, y_K) in (0, 1)."""
        return (self.attention(maps) @ self.grid).flatten(1)


def pretrain_by_reconstruction(
    head: SpatialSoftmax,
    maps: torch.Tensor,
    thumbnails: torch.Tensor,
    steps: int = 1000,
    batch_size: int = 256,
    lr: float = 1e-3,
    hidden: int = 512,
    generator: torch.Generator | None = None,
) -> list[float]:
    """Train `head` in place as the encoder of a deep spatial autoencoder (Finn et al. 2016):
    its keypoints alone must reconstruct a small thumbnail of each frame, so they come to mark
    where the objects are, with no labels. maps [N, C, H, W], thumbnails [N, 3, h, w] in [0, 1].
    Returns the reconstruction loss of every step."""
    if len(maps) != len(thumbnails):
        raise ValueError(f"{len(maps)} maps but {len(thumbnails)} thumbnails")
    size = thumbnails[0].numel()
    decoder = nn.Sequential(nn.Linear(head.output_dim, hidden), nn.ReLU(), nn.Linear(hidden, size))
    optimizer = torch.optim.Adam([*head.parameters(), *decoder.parameters()], lr=lr)
    head.train()
    losses = []
    for _ in range(steps):
        idx = torch.randint(len(maps), (min(batch_size, len(maps)),), generator=generator)
        loss = F.mse_loss(decoder(head(maps[idx])), thumbnails[idx].reshape(len(idx), size))
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        losses.append(loss.item())
    return losses
