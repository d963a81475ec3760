"""BYOL (Grill et al. 2020) for one camera: fine-tune a ResNet-18 on play frames, no labels.

An online network (backbone -> projector -> predictor) learns to predict the target
network's projection of another augmented view of the same image. The target network is
an exponential moving average of the online one and gets no gradient; its momentum rises
from `base_momentum` to 1 on a cosine, as in BYOL. The paper (C-BeT section 5.1) embeds each
camera with such a backbone: 512 numbers per frame.
"""

from __future__ import annotations

import contextlib
import copy
import json
import math
from dataclasses import asdict, dataclass, fields
from pathlib import Path

import numpy as np
import torch
import torch.nn as nn
import torch.nn.functional as F
import torchvision
from torchvision.transforms import v2

from cbet_pipeline.files import staged_directory
from cbet_pipeline.precision import resolve_precision
from cbet_pipeline.progress import progress
from cbet_pipeline.seeding import seed_everything

EMBEDDING_DIM = 512  # ResNet-18's pooled features
AUGMENTATIONS = ("byol", "shift")


@dataclass
class BYOLConfig:
    image_size: int = 96
    projector_hidden: int = 1024  # BYOL uses 4096; smaller is plenty for 96 x 96 play frames on a CPU
    projection_dim: int = 256
    predictor_hidden: int = 1024
    base_momentum: float = 0.99
    # Defaults are BYOL's, except where they would teach invariance to what the task is about
    # (paper section 5.4): conf/base/parameters_encode.yml sets milder crops, no flips and no
    # grayscale for block push, whose blocks differ only by colour and position.
    crop_scale: tuple[float, float] = (0.2, 1.0)
    hflip_prob: float = 0.5
    color_jitter: tuple[float, float, float, float] = (
        0.4,
        0.4,
        0.2,
        0.1,
    )  # brightness contrast saturation hue
    color_jitter_prob: float = 0.8
    grayscale_prob: float = 0.2
    blur_prob: float = 0.5
    blur_kernel: int = 9
    blur_sigma: tuple[float, float] = (0.1, 2.0)
    # "byol": the crops, flips, colour, grayscale and blur above. "shift": for manipulation
    # frames, where the task is *where* things are: a random shift of up to `shift_pixels`
    # (pad with the edge pixels, crop back, as in DrQ) and mild brightness/contrast only; no
    # scale change, blur, flip or grayscale, so every pixel stays within the shift of its place.
    augmentation: str = "byol"
    shift_pixels: int = 4
    shift_brightness_contrast: tuple[float, float] = (0.2, 0.2)
    # "bfloat16": autocast + channels-last, 3-4x faster on CPUs with AMX/AVX512-BF16 (and GPUs),
    # 30x slower elsewhere; "float32"; "auto": bfloat16 where native (`cbet_pipeline.precision`).
    # Saved resolved: embedding always uses the precision the encoder was trained with.
    precision: str = "auto"

    def __post_init__(self) -> None:
        self.precision = resolve_precision(self.precision)
        if self.augmentation not in AUGMENTATIONS:
            raise ValueError(f"augmentation must be one of {AUGMENTATIONS}, got {self.augmentation!r}")
        if self.shift_pixels < 0:
            raise ValueError(f"shift_pixels must be >= 0, got {self.shift_pixels}")

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> BYOLConfig:
        known = {f.name for f in fields(cls)}
        values = {k: tuple(v) if isinstance(v, list) else v for k, v in d.items() if k in known}
        return cls(**values)


def autocast(precision: str):
    """bf16 autocast on the CPU when asked for (or `auto` on a CPU with native bf16), else a no-op context."""
    if resolve_precision(precision) == "bfloat16":
        return torch.autocast("cpu", dtype=torch.bfloat16)
    return contextlib.nullcontext()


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
            raise ValueError(
                f"{path}: not ResNet-18 weights (missing {missing[:3]}, unexpected {unexpected[:3]})"
            )
    net.fc = nn.Identity()
    return net.to(memory_format=torch.channels_last)


def mlp(in_dim: int, hidden: int, out_dim: int) -> nn.Sequential:
    return nn.Sequential(
        nn.Linear(in_dim, hidden), nn.BatchNorm1d(hidden), nn.ReLU(inplace=True), nn.Linear(hidden, out_dim)
    )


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
        views = torch.cat([view1, view2]).contiguous(memory_format=torch.channels_last)
        n = len(view1)
        with autocast(self.config.precision):
            online = self.predictor(self.online_projector(self.online_backbone(views))).float()
            with torch.no_grad():
                target = self.target_projector(self.target_backbone(views)).float()
        # One pass over both views; batch-norm statistics then span 2B images, as in BYOL's
        # implementations that concatenate the views.
        return (_regression(online[:n], target[n:]) + _regression(online[n:], target[:n])).mean()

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
    if config.augmentation == "shift":
        brightness, contrast = config.shift_brightness_contrast
        return v2.Compose(
            [
                v2.RandomCrop(config.image_size, padding=config.shift_pixels, padding_mode="edge"),
                v2.ColorJitter(brightness=brightness, contrast=contrast),
                v2.Normalize(mean=IMAGENET_MEAN, std=IMAGENET_STD),
            ]
        )
    return v2.Compose(
        [
            v2.RandomResizedCrop(config.image_size, scale=tuple(config.crop_scale), antialias=True),
            v2.RandomHorizontalFlip(p=config.hflip_prob),
            v2.RandomApply([v2.ColorJitter(*config.color_jitter)], p=config.color_jitter_prob),
            v2.RandomGrayscale(p=config.grayscale_prob),
            v2.RandomApply(
                [v2.GaussianBlur(config.blur_kernel, sigma=tuple(config.blur_sigma))], p=config.blur_prob
            ),
            v2.Normalize(mean=IMAGENET_MEAN, std=IMAGENET_STD),
        ]
    )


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


def normalised_images(frames: np.ndarray | torch.Tensor) -> torch.Tensor:
    """uint8 [N, H, W, 3] -> the backbone's input: ImageNet-normalised float, channels-last."""
    mean = torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1)
    std = torch.tensor(IMAGENET_STD).view(1, 3, 1, 1)
    return ((to_float_images(frames) - mean) / std).contiguous(memory_format=torch.channels_last)


@torch.no_grad()
def embed_frames(
    backbone: nn.Module,
    frames: np.ndarray,
    batch_size: int = 256,
    precision: str = "float32",
    desc: str = "embed",
    show_progress: bool = True,
) -> np.ndarray:
    """512-D features of every frame (eval mode: deterministic), float32 [N, 512]."""
    backbone.eval()
    out = np.empty((len(frames), EMBEDDING_DIM), dtype=np.float32)
    bar = progress(total=len(frames), desc=desc, unit="img", disable=not show_progress)
    for i in range(0, len(frames), batch_size):
        x = normalised_images(frames[i : i + batch_size])
        with autocast(precision):
            out[i : i + len(x)] = backbone(x).float().numpy()
        bar.update(len(x))
    bar.close()
    return out


STAGES = ("layer1", "layer2", "layer3", "layer4")


def backbone_stages(
    backbone: nn.Module, x: torch.Tensor, stages: list[str] | tuple[str, ...]
) -> dict[str, torch.Tensor]:
    """The spatial feature maps [N, C, H, W] of the named ResNet stages, running only as deep as needed."""
    unknown = sorted(set(stages) - set(STAGES))
    if unknown:
        raise ValueError(f"unknown ResNet stages {unknown}; known: {list(STAGES)}")
    x = backbone.maxpool(backbone.relu(backbone.bn1(backbone.conv1(x))))
    out = {}
    for name in STAGES[: max(STAGES.index(s) for s in stages) + 1]:
        x = getattr(backbone, name)(x)
        if name in stages:
            out[name] = x
    return out


@torch.no_grad()
def feature_maps(
    backbone: nn.Module,
    frames: np.ndarray,
    stages: list[str] | tuple[str, ...] = ("layer3",),
    batch_size: int = 256,
    precision: str = "float32",
    dtype: np.dtype = np.float16,
) -> dict[str, np.ndarray]:
    """{stage: [N, C, H, W]} spatial feature maps of every frame (eval mode), stored as `dtype`.

    float16 halves the memory and disk of float32; post-ReLU activations stay far inside its range."""
    backbone.eval()
    out: dict[str, np.ndarray] = {}
    for i in range(0, len(frames), batch_size):
        with autocast(precision):
            maps = backbone_stages(backbone, normalised_images(frames[i : i + batch_size]), stages)
        for name, m in maps.items():
            if name not in out:
                out[name] = np.empty((len(frames), *m.shape[1:]), dtype=dtype)
            out[name][i : i + len(m)] = m.float().numpy()
    return out


# ------------------------------------------------------------------ saved encoders
ENCODER_CONFIG_FILE = "config.json"
ENCODER_WEIGHTS_FILE = "backbone.pt"


def save_encoder(
    backbone: nn.Module, config: BYOLConfig, directory: str | Path, metadata: dict | None = None
) -> Path:
    """One camera's encoder: the backbone's state dict beside its config, replaced atomically."""
    directory = Path(directory)
    payload = {"byol": config.to_dict(), "embedding_dim": EMBEDDING_DIM, "metadata": metadata or {}}
    with staged_directory(directory) as tmp:
        (tmp / ENCODER_CONFIG_FILE).write_text(json.dumps(payload, indent=1))
        torch.save(backbone.state_dict(), tmp / ENCODER_WEIGHTS_FILE)
    return directory


def load_encoder(directory: str | Path) -> tuple[nn.Module, BYOLConfig, dict]:
    """(backbone in eval mode, its BYOL config, metadata) from a folder written by `save_encoder`."""
    directory = Path(directory)
    config_path = directory / ENCODER_CONFIG_FILE
    try:
        payload = json.loads(config_path.read_text())
        config = BYOLConfig.from_dict(payload["byol"])
    except (OSError, json.JSONDecodeError, KeyError, TypeError) as err:
        raise ValueError(f"{config_path}: not a readable encoder config ({err})") from err
    backbone = resnet18_backbone()
    weights = directory / ENCODER_WEIGHTS_FILE
    try:
        state = torch.load(weights, map_location="cpu", weights_only=True)
        backbone.load_state_dict(state)
    except Exception as err:  # noqa: BLE001 - torch raises pickle, runtime and OS errors for bad files
        raise ValueError(
            f"{weights}: not a readable ResNet-18 state dict ({str(err).splitlines()[0]})"
        ) from err
    return backbone.eval(), config, payload.get("metadata", {})


@dataclass
class BYOLTrainConfig:
    steps: int = 300  # optimisation steps; a fixed count keeps the cost independent of the data size
    batch_size: int = 64
    lr: float = 3e-4
    weight_decay: float = 1e-6
    seed: int = 0
    num_threads: int = 2
    log_every: int = 25  # steps per history record (mean loss over them)


def train_byol(
    model: BYOL,
    frames: np.ndarray,
    config: BYOLTrainConfig,
    on_record=None,
    desc: str = "byol",
) -> list[dict]:
    """Fine-tune `model` on uint8 frames [N, H, W, 3] (the training split of one camera).

    Every step draws a batch without replacement (a new permutation when the frames run
    out), two fresh augmented views per image, takes an AdamW step on the online network and
    moves the target network with the scheduled momentum. Returns history records
    {step, byol_loss, momentum} every `log_every` steps (and calls `on_record(record)`)."""
    if len(frames) < 2:
        raise ValueError("BYOL needs at least 2 frames (batch norm in the projector)")
    if config.steps < 1 or config.batch_size < 2:
        raise ValueError(f"steps must be >= 1 and batch_size >= 2, got {config.steps}, {config.batch_size}")
    generator = seed_everything(config.seed, config.num_threads)
    augment = make_augmentation(model.config)
    batch_size = min(config.batch_size, len(frames))
    optimizer = torch.optim.AdamW(
        list(model.online_parameters()), lr=config.lr, weight_decay=config.weight_decay
    )
    history: list[dict] = []
    bar = progress(total=config.steps, desc=desc, unit="step")
    model.train()
    order, cursor, losses = torch.randperm(len(frames), generator=generator), 0, []
    for step in range(config.steps):
        if cursor + batch_size > len(order):
            order, cursor = torch.randperm(len(frames), generator=generator), 0
        idx = order[cursor : cursor + batch_size].numpy()
        cursor += batch_size
        v1, v2_ = two_views(to_float_images(frames[np.sort(idx)]), augment)
        loss = model.loss(v1, v2_)
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()
        momentum = target_momentum(step, config.steps, model.config.base_momentum)
        model.update_target(momentum)
        losses.append(loss.item())
        bar.update()
        if len(losses) == config.log_every or step == config.steps - 1:
            record = {"step": step + 1, "byol_loss": float(np.mean(losses)), "momentum": momentum}
            history.append(record)
            bar.set_postfix(loss=f"{record['byol_loss']:.3f}")
            losses = []
            if on_record:
                on_record(record)
    bar.close()
    model.eval()
    return history
