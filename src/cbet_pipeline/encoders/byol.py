"""BYOL (Grill et al. 2020) for one camera: fine-tune a ResNet-18 on play frames, no labels.

An online network (backbone -> projector -> predictor) learns to predict the target
network's projection of another augmented view of the same image. The target network is
an exponential moving average of the online one and gets no gradient; its momentum rises
from `base_momentum` to 1 on a cosine, as in BYOL. The paper (C-BeT section 5.1) embeds each
camera with such a backbone: 512 numbers per frame.
"""

from __future__ import annotations

import copy
import math
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F
import torchvision
from torchvision.transforms import v2

from cbet_pipeline.progress import progress

EMBEDDING_DIM = 512  # ResNet-18's pooled features


@dataclass
class BYOLConfig:
    image_size: int = 96
    projector_hidden: int = 1024  # BYOL uses 4096; smaller is plenty for 96 x 96 play frames on a CPU
    projection_dim: int = 256
    predictor_hidden: int = 1024
    base_momentum: float = 0.99
    crop_scale: tuple[float, float] = (0.2, 1.0)
    color_jitter: tuple[float, float, float, float] = (0.4, 0.4, 0.2, 0.1)  # brightness contrast saturation hue
    color_jitter_prob: float = 0.8
    grayscale_prob: float = 0.2
    blur_prob: float = 0.5
    blur_kernel: int = 9
    blur_sigma: tuple[float, float] = (0.1, 2.0)

    def to_dict(self) -> dict:
        return asdict(self)


def resnet18_backbone(weights_path: str | Path | None = None) -> nn.Module:
    """torchvision's ResNet-18 without its classifier: images [B, 3, H, W] -> [B, 512].

    Random initial weights unless `weights_path` names a local ImageNet state dict
    (nothing is downloaded)."""
    net = torchvision.models.resnet18(weights=None)
    if weights_path is not None:
        path = Path(weights_path)
        if not path.is_file():
            raise FileNotFoundError(f"{path}: ResNet-18 weights file not found")
        try:
            state = torch.load(path, map_location="cpu", weights_only=True)
        except Exception as err:  # noqa: BLE001 - torch raises several types for a bad file
            raise ValueError(f"{path}: not a readable state dict ({err})") from err
        state = {k: v for k, v in state.items() if not k.startswith("fc.")}
        try:
            missing, unexpected = net.load_state_dict(state, strict=False)
        except RuntimeError as err:  # shape mismatches
            raise ValueError(f"{path}: not ResNet-18 weights ({str(err).splitlines()[0]})") from err
        if unexpected or [k for k in missing if not k.startswith("fc.")]:
            raise ValueError(f"{path}: not ResNet-18 weights (missing {missing[:3]}, unexpected {unexpected[:3]})")
    net.fc = nn.Identity()
    return net


def mlp(in_dim: int, hidden: int, out_dim: int) -> nn.Sequential:
    return nn.Sequential(nn.Linear(in_dim, hidden), nn.BatchNorm1d(hidden), nn.ReLU(inplace=True),
                         nn.Linear(hidden, out_dim))


class BYOL(nn.Module):
    def __init__(self, config: BYOLConfig, backbone: nn.Module | None = None):
        super().__init__()
        self.config = config
        self.online_backbone = backbone if backbone is not None else resnet18_backbone()
        self.online_projector = mlp(EMBEDDING_DIM, config.projector_hidden, config.projection_dim)
        self.predictor = mlp(config.projection_dim, config.predictor_hidden, config.projection_dim)
        self.target_backbone = copy.deepcopy(self.online_backbone)
        self.target_projector = copy.deepcopy(self.online_projector)
        for p in self.target_parameters():
            p.requires_grad_(False)

    def online_parameters(self):
        yield from self.online_backbone.parameters()
        yield from self.online_projector.parameters()
        yield from self.predictor.parameters()

    def target_parameters(self):
        yield from self.target_backbone.parameters()
        yield from self.target_projector.parameters()

    def loss(self, view1: torch.Tensor, view2: torch.Tensor) -> torch.Tensor:
        """Symmetric BYOL loss: each view's prediction against the other view's target projection."""
        online1 = self.predictor(self.online_projector(self.online_backbone(view1)))
        online2 = self.predictor(self.online_projector(self.online_backbone(view2)))
        with torch.no_grad():
            target1 = self.target_projector(self.target_backbone(view1))
            target2 = self.target_projector(self.target_backbone(view2))
        return (_regression(online1, target2) + _regression(online2, target1)).mean()

    @torch.no_grad()
    def update_target(self, momentum: float) -> None:
        """target <- momentum * target + (1 - momentum) * online (buffers copied as they are)."""
        pairs = [(self.online_backbone, self.target_backbone), (self.online_projector, self.target_projector)]
        for online, target in pairs:
            for po, pt in zip(online.parameters(), target.parameters()):
                pt.mul_(momentum).add_(po.detach(), alpha=1.0 - momentum)
            for bo, bt in zip(online.buffers(), target.buffers()):
                bt.copy_(bo)


def _regression(prediction: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    return 2 - 2 * F.cosine_similarity(prediction, target.detach(), dim=-1)


def target_momentum(step: int, total_steps: int, base: float) -> float:
    """BYOL's schedule: from `base` at step 0 up to 1 at the last step, on a cosine."""
    if total_steps <= 1:
        return base
    return 1 - (1 - base) * (math.cos(math.pi * step / (total_steps - 1)) + 1) / 2


def make_augmentation(config: BYOLConfig) -> v2.Compose:
    """One random view of a float image [3, H, W] in [0, 1] (normalised with ImageNet statistics)."""
    return v2.Compose([
        v2.RandomResizedCrop(config.image_size, scale=tuple(config.crop_scale), antialias=True),
        v2.RandomHorizontalFlip(),
        v2.RandomApply([v2.ColorJitter(*config.color_jitter)], p=config.color_jitter_prob),
        v2.RandomGrayscale(p=config.grayscale_prob),
        v2.RandomApply([v2.GaussianBlur(config.blur_kernel, sigma=tuple(config.blur_sigma))], p=config.blur_prob),
        v2.Normalize(mean=IMAGENET_MEAN, std=IMAGENET_STD),
    ])


IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


def to_float_images(frames: np.ndarray | torch.Tensor) -> torch.Tensor:
    """uint8 [N, H, W, 3] -> float [N, 3, H, W] in [0, 1]."""
    x = torch.as_tensor(np.asarray(frames))
    if x.dtype != torch.uint8 or x.ndim != 4 or x.shape[-1] != 3:
        raise ValueError(f"frames must be uint8 [N, H, W, 3], got {x.dtype} {tuple(x.shape)}")
    return x.permute(0, 3, 1, 2).float().div_(255.0)


def two_views(images: torch.Tensor, augment: v2.Compose) -> tuple[torch.Tensor, torch.Tensor]:
    """Independent random augmentations per image and per view (v2 would share them across a batch)."""
    v1 = torch.stack([augment(img) for img in images])
    v2_ = torch.stack([augment(img) for img in images])
    return v1, v2_


@torch.no_grad()
def embed_frames(backbone: nn.Module, frames: np.ndarray, batch_size: int = 256, desc: str = "embed") -> np.ndarray:
    """512-D features of every frame (eval mode: deterministic), float32 [N, 512]."""
    backbone.eval()
    mean = torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1)
    std = torch.tensor(IMAGENET_STD).view(1, 3, 1, 1)
    out = np.empty((len(frames), EMBEDDING_DIM), dtype=np.float32)
    bar = progress(total=len(frames), desc=desc, unit="img")
    for i in range(0, len(frames), batch_size):
        x = (to_float_images(frames[i : i + batch_size]) - mean) / std
        out[i : i + len(x)] = backbone(x).numpy()
        bar.update(len(x))
    bar.close()
    return out


@dataclass
class BYOLTrainConfig:
    epochs: int = 10
    batch_size: int = 64
    lr: float = 3e-4
    weight_decay: float = 1e-6
    seed: int = 0
    num_threads: int = 2


def train_byol(
    model: BYOL,
    frames: np.ndarray,
    config: BYOLTrainConfig,
    on_epoch_end=None,
) -> list[dict]:
    """Fine-tune `model` on uint8 frames [N, H, W, 3] (the training split of one camera).

    Every step draws two fresh augmented views per image, takes an Adam step on the online
    network and moves the target network with the scheduled momentum. Returns the
    per-epoch mean losses (and calls `on_epoch_end(epoch, record)`)."""
    if len(frames) < 2:
        raise ValueError("BYOL needs at least 2 frames (batch norm in the projector)")
    torch.set_num_threads(config.num_threads)
    torch.manual_seed(config.seed)
    generator = torch.Generator().manual_seed(config.seed)
    augment = make_augmentation(model.config)
    images = to_float_images(frames)
    optimizer = torch.optim.AdamW(list(model.online_parameters()), lr=config.lr, weight_decay=config.weight_decay)
    steps_per_epoch = max(1, len(images) // config.batch_size)  # drop the last partial batch
    total = config.epochs * steps_per_epoch
    history: list[dict] = []
    bar = progress(total=total, desc="byol", unit="step")
    model.train()
    step = 0
    for epoch in range(config.epochs):
        order = torch.randperm(len(images), generator=generator)
        losses = []
        for i in range(steps_per_epoch):
            batch = images[order[i * config.batch_size : (i + 1) * config.batch_size]]
            if len(batch) < 2:
                continue
            v1, v2_ = two_views(batch, augment)
            loss = model.loss(v1, v2_)
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
            model.update_target(target_momentum(step, total, model.config.base_momentum))
            losses.append(loss.item())
            step += 1
            bar.update()
        record = {"epoch": epoch, "byol_loss": float(np.mean(losses)) if losses else float("nan")}
        history.append(record)
        bar.set_postfix(loss=f"{record['byol_loss']:.3f}")
        if on_epoch_end:
            on_epoch_end(epoch, record)
    bar.close()
    model.eval()
    return history
