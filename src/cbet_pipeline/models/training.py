"""The C-BeT training loop: AdamW, gradient clipping, per-epoch validation, and a checkpoint
with optimizer state after every epoch so an interrupted run resumes where it stopped.

Inside a `torch.distributed` process group (`cbet_pipeline.distributed` starts one) the same
loop is data parallel: every rank draws the same shuffled order, takes slice `rank` of each
global batch, and PyTorch's DistributedDataParallel all-reduces the gradients; its own
random draws (future goals, dropout) come from a stream seeded by (seed, epoch, rank). Rank 0
alone validates, writes the checkpoint and calls `on_epoch_end`."""

from __future__ import annotations

import hashlib
import json
import math
import os
import time
from collections.abc import Callable
from contextlib import nullcontext
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import torch
import torch.distributed as dist
from torch.nn.parallel import DistributedDataParallel

from cbet_pipeline.data.windows import (
    Batch,
    WindowSampler,
)
from cbet_pipeline.files import staged_file
from cbet_pipeline.models.cbet import CBeT
from cbet_pipeline.progress import progress
from cbet_pipeline.seeding import derived_seed, seed_everything


@dataclass
class TrainConfig:
    epochs: int = 350
    batch_size: int = 64
    lr: float = 1e-4
    weight_decay: float = 0.1
    betas: tuple[float, float] = (0.9, 0.95)
    grad_clip: float = 1.0
    seed: int = 0
    num_threads: int = 2
    validation_batches: int = 50  # per epoch, fixed windows and goals
    lr_schedule: str = "constant"  # "constant" (paper) or "cosine" (linear warmup, then cosine to 10%)
    warmup_steps: int = 500
    device: str = "auto"  # "auto": the process's CUDA device when there is one, else "cpu"
    precision: str = "auto"  # "auto": bfloat16 autocast on CUDA, float32 on the CPU; or "bfloat16", "float32"

    def __post_init__(self) -> None:
        """Refuse a recipe that would train nothing or nonsense (epochs -1 once saved an untrained
        policy over the trained one) before any work."""
        for name in ("epochs", "batch_size", "num_threads"):
            if getattr(self, name) < 1:
                raise ValueError(f"TrainConfig.{name} must be at least 1, got {getattr(self, name)}")
        for name in ("validation_batches", "warmup_steps", "weight_decay"):
            if getattr(self, name) < 0:
                raise ValueError(f"TrainConfig.{name} must not be negative, got {getattr(self, name)}")
        for name in ("lr", "grad_clip"):
            if not getattr(self, name) > 0:
                raise ValueError(f"TrainConfig.{name} must be positive, got {getattr(self, name)}")
        if not all(0 <= b < 1 for b in self.betas):
            raise ValueError(f"TrainConfig.betas must lie in [0, 1), got {self.betas}")
        if self.lr_schedule not in ("constant", "cosine"):
            raise ValueError(
                f"TrainConfig.lr_schedule must be 'constant' or 'cosine', got {self.lr_schedule!r}"
            )


TRAIN_PRECISIONS = ("auto", "bfloat16", "float32")


def training_device(config: TrainConfig) -> torch.device:
    """The device a run trains on: under torchrun each rank takes its LOCAL_RANK's GPU."""
    if config.device != "auto":
        return torch.device(config.device)
    if not torch.cuda.is_available():
        return torch.device("cpu")
    return torch.device("cuda", int(os.environ.get("LOCAL_RANK", "0")) % torch.cuda.device_count())


def autocast_dtype(config: TrainConfig, device: torch.device) -> torch.dtype | None:
    """bfloat16 where it helps (CUDA); None means plain float32. bf16 on CPUs without native
    support is emulated and far slower, so `auto` never picks it there."""
    if config.precision not in TRAIN_PRECISIONS:
        raise ValueError(f"precision must be one of {TRAIN_PRECISIONS}, got {config.precision!r}")
    if config.precision == "bfloat16" or (config.precision == "auto" and device.type == "cuda"):
        return torch.bfloat16
    return None


@dataclass(frozen=True)
class DataParallel:
    """Where this process sits in a data-parallel run (rank 0 of 1 outside a process group)."""

    rank: int = 0
    world_size: int = 1

    @classmethod
    def current(cls) -> DataParallel:
        if dist.is_available() and dist.is_initialized():
            return cls(dist.get_rank(), dist.get_world_size())
        return cls()

    @property
    def is_main(self) -> bool:
        return self.rank == 0

    def shard(self, idx: torch.Tensor) -> torch.Tensor:
        """This rank's slice of a global batch (slices differ in size by at most one)."""
        return idx.tensor_split(self.world_size)[self.rank]

    def loss_scale(self, local_size: int, global_size: int) -> float:
        """The weight of this rank's mean loss that makes DDP's average the global batch's mean."""
        return local_size * self.world_size / global_size

    def stream_seed(self, seed: int, epoch: int) -> int:
        """The seed of this rank's own draws in `epoch`: resumable without saved state."""
        return derived_seed(seed, epoch, self.rank)


class TrainingObjective(torch.nn.Module):
    """A model's training losses as a forward pass: DistributedDataParallel synchronises the
    gradients of what its wrapped module's forward computed, and `losses` is not `forward`."""

    def __init__(self, model: torch.nn.Module):
        super().__init__()
        self.model = model

    def forward(self, batch: Batch, bin_centers: torch.Tensor) -> dict[str, torch.Tensor]:
        return self.model.losses(batch, bin_centers)


def learning_rate(config: TrainConfig, step: int, total_steps: int) -> float:
    if config.lr_schedule == "constant":
        return config.lr
    if config.lr_schedule != "cosine":
        raise ValueError(f"unknown lr_schedule {config.lr_schedule!r}")
    if step < config.warmup_steps:
        return config.lr * (step + 1) / config.warmup_steps
    progress = min(1.0, (step - config.warmup_steps) / max(1, total_steps - config.warmup_steps))
    return config.lr * (0.1 + 0.9 * 0.5 * (1 + math.cos(math.pi * progress)))


@dataclass
class TrainResult:
    history: list[dict] = field(default_factory=list)
    resumed_from_epoch: int = 0
    wall_s: float = 0.0
    samples_per_s: float = float("nan")  # of this process (one rank of a data-parallel run)
    training_windows: int = 0
    world_size: int = 1


def make_optimizer(model: torch.nn.Module, config: TrainConfig) -> torch.optim.AdamW:
    """AdamW with weight decay on matrix weights only (not biases, norms or positions). A model
    with `learning_rate_scale(name)` gets its parameters' learning rates scaled (group "lr_scale")."""
    scale_of = getattr(model, "learning_rate_scale", lambda name: 1.0)
    by_kind: dict[tuple[bool, float], list] = {}
    for name, p in model.named_parameters():
        by_kind.setdefault((p.ndim >= 2 and name != "pos", float(scale_of(name))), []).append(p)
    groups = [
        {"params": params, "weight_decay": config.weight_decay if decay else 0.0, "lr_scale": scale}
        for (decay, scale), params in sorted(by_kind.items(), key=lambda kv: (not kv[0][0], -kv[0][1]))
    ]
    # fused: one kernel for the whole update instead of a dozen per-tensor ops (CPU supported)
    return torch.optim.AdamW(groups, lr=config.lr, betas=tuple(config.betas), fused=True)


def batch_losses(model: CBeT, batch: Batch, bin_centers: torch.Tensor) -> dict[str, torch.Tensor]:
    """The model's own losses of one batch (BeT's for C-BeT, MSE for continuous heads)."""
    return model.losses(batch, bin_centers)


def training_step(
    model: CBeT,
    optimizer: torch.optim.Optimizer,
    sampler: WindowSampler,
    idx: torch.Tensor,
    bin_centers: torch.Tensor,
    grad_clip: float,
    generator: torch.Generator | None = None,
    objective: Callable[[Batch, torch.Tensor], dict[str, torch.Tensor]] | None = None,
    loss_scale: float = 1.0,
    device: torch.device | None = None,
    autocast: torch.dtype | None = None,
) -> dict[str, float]:
    """One full step: gather the batch, forward, backward, clip, update.

    `objective` computes the losses instead of the model (a DDP-wrapped `TrainingObjective`);
    `loss_scale` weights this rank's mean so that the ranks' average is the global batch's."""
    batch = sampler.batch(idx, generator)
    if device is not None and device.type != "cpu":
        batch = batch.to(device)
    with torch.autocast(device.type, dtype=autocast) if autocast is not None else nullcontext():
        losses = (objective or model.losses)(batch, bin_centers)
    optimizer.zero_grad(set_to_none=True)
    (losses["loss"] * loss_scale if loss_scale != 1.0 else losses["loss"]).backward()
    torch.nn.utils.clip_grad_norm_(model.parameters(), grad_clip, foreach=True)
    optimizer.step()
    if after_step := getattr(model, "after_step", None):  # e.g. target networks following
        after_step()
    return {k: v.detach() for k, v in losses.items()}


@torch.no_grad()
def evaluate_loss(
    model: CBeT,
    sampler: WindowSampler,
    bin_centers: torch.Tensor,
    batch_size: int,
    batches: int,
    seed: int = 1234,
    device: torch.device | None = None,
) -> dict[str, float]:
    """Mean losses over a fixed set of windows and goals (same every epoch)."""
    if len(sampler) == 0:
        return {}
    model.eval()
    g = torch.Generator().manual_seed(seed)
    totals: dict[str, float] = {}
    n = 0
    for i, batch in enumerate(sampler.epoch(batch_size, g)):
        if i >= batches:
            break
        if device is not None and device.type != "cpu":
            batch = batch.to(device)
        losses = batch_losses(model, batch, bin_centers)
        for k, v in losses.items():
            totals[k] = totals.get(k, 0.0) + float(v) * len(batch.obs)
        n += len(batch.obs)
    model.train()
    return {k: v / n for k, v in totals.items()}


def run_fingerprint(model: CBeT, config: TrainConfig, data_fingerprint: str, world_size: int = 1) -> str:
    """What a checkpoint must match to be resumed: model config, training config, data, and
    the number of data-parallel ranks (another count gives other batches)."""
    run = {"model": model.config.to_json(), "train": asdict(config), "data": data_fingerprint}
    blob = json.dumps({**run, **({"world_size": world_size} if world_size > 1 else {})}, sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()[:16]


def _save_atomic(obj: dict, path: Path) -> None:
    with (
        staged_file(path) as tmp,
        open(tmp, "wb") as f,
    ):  # a file object: torch.save would name the archive after the stage
        torch.save(obj, f)


def train(
    model: CBeT,
    train_sampler: WindowSampler,
    validation_sampler: WindowSampler | None,
    bin_centers: np.ndarray,
    config: TrainConfig,
    checkpoint_path: str | Path | None = None,
    data_fingerprint: str = "",
    on_epoch_end: Callable[[int, dict], None] | None = None,
    stop_after_epochs: int | None = None,
) -> TrainResult:
    """Train in place. With `checkpoint_path`, resume a matching checkpoint and write one
    after every epoch. `stop_after_epochs` ends early (to test interruption). Inside a process
    group, train data parallel (the module docstring)."""
    generator = seed_everything(config.seed, config.num_threads)
    parallel = DataParallel.current()
    device = training_device(config)
    autocast = autocast_dtype(config, device)
    model.to(device)
    centers = torch.from_numpy(np.asarray(bin_centers, np.float32)).to(device)
    optimizer = make_optimizer(model, config)
    objective = None
    if parallel.world_size > 1:
        objective = DistributedDataParallel(TrainingObjective(model), broadcast_buffers=False,
                                            device_ids=[device.index] if device.type == "cuda" else None)  # fmt: skip
    fingerprint = run_fingerprint(model, config, data_fingerprint, parallel.world_size)
    result = TrainResult(training_windows=len(train_sampler), world_size=parallel.world_size)
    start_epoch = 0
    ckpt_path = Path(checkpoint_path) if checkpoint_path else None
    if ckpt_path and ckpt_path.is_file():
        ckpt = torch.load(ckpt_path, weights_only=True, map_location=device)
        if ckpt.get("fingerprint") == fingerprint:
            model.load_state_dict(ckpt["model"])
            optimizer.load_state_dict(ckpt["optimizer"])
            generator.set_state(ckpt["generator"].cpu())
            torch.set_rng_state(ckpt["torch_rng"].cpu())
            start_epoch = int(ckpt["epoch"]) + 1
            result.history = json.loads(ckpt["history"])
            result.resumed_from_epoch = start_epoch
    if len(train_sampler) == 0:
        raise ValueError("no training windows: episodes are shorter than window + goal + 1 steps")

    model.train()
    t0 = time.perf_counter()
    samples = 0
    steps_per_epoch = (len(train_sampler) + config.batch_size - 1) // config.batch_size
    bar = progress(total=(config.epochs - start_epoch) * steps_per_epoch, desc="train", unit="step",
                   disable=not parallel.is_main)  # fmt: skip
    for epoch in range(start_epoch, config.epochs):
        sums: dict[str, float] = {}
        order = torch.randperm(len(train_sampler), generator=generator)  # the same on every rank
        draws = generator
        if parallel.world_size > 1:  # this rank's own goals and dropout
            stream = parallel.stream_seed(config.seed, epoch)
            draws = torch.Generator().manual_seed(stream)
            torch.manual_seed(stream)
        for i in range(0, len(order), config.batch_size):
            idx = order[i : i + config.batch_size]
            lr = learning_rate(
                config, epoch * steps_per_epoch + i // config.batch_size, config.epochs * steps_per_epoch
            )
            for group in optimizer.param_groups:
                group["lr"] = lr * group.get("lr_scale", 1.0)
            bar.update()
            if len(idx) < parallel.world_size:  # a last batch too small to give every rank a window
                continue
            local = parallel.shard(idx)
            losses = training_step(model, optimizer, train_sampler, local, centers, config.grad_clip, draws,
                                   objective, parallel.loss_scale(len(local), len(idx)), device, autocast)  # fmt: skip
            for k, v in losses.items():
                sums[k] = sums.get(k, 0.0) + float(v) * len(local)
            samples += len(local)
        if parallel.world_size > 1:  # the global batch means, as one process would log them
            totals = torch.tensor([sums[k] for k in sorted(sums)], dtype=torch.float64, device=device)
            dist.all_reduce(totals)
            sums = dict(zip(sorted(sums), totals.tolist()))
        record = {"epoch": epoch, "lr": lr, **{f"train_{k}": v / len(order) for k, v in sums.items()}}
        if validation_sampler is not None and parallel.is_main:
            val = evaluate_loss(
                model,
                validation_sampler,
                centers,
                config.batch_size,
                config.validation_batches,
                device=device,
            )
            record.update({f"validation_{k}": v for k, v in val.items()})
        result.history.append(record)
        bar.set_postfix(
            loss=f"{record['train_loss']:.3f}", val=f"{record.get('validation_loss', float('nan')):.3f}"
        )
        if ckpt_path and parallel.is_main:
            _save_atomic(
                {
                    "fingerprint": fingerprint,
                    "epoch": epoch,
                    "model": model.state_dict(),
                    "optimizer": optimizer.state_dict(),
                    "generator": generator.get_state(),
                    "torch_rng": torch.get_rng_state(),
                    "history": json.dumps(result.history),
                },
                ckpt_path,
            )
        if on_epoch_end and parallel.is_main:
            on_epoch_end(epoch, record)
        if stop_after_epochs is not None and epoch + 1 - start_epoch >= stop_after_epochs:
            break
    bar.close()
    result.wall_s = time.perf_counter() - t0
    result.samples_per_s = samples / result.wall_s if result.wall_s > 0 else float("nan")
    model.eval()
    model.to("cpu")  # the policy acts on the CPU, beside the simulator
    return result
