"""Data-parallel training on PyTorch's own engines: DistributedDataParallel over gloo (CPU) or
NCCL (GPU), workers started by torch's elastic launcher, the one `torchrun` uses.

`run_data_parallel` starts N workers on this machine, each running the same function inside
one process group; `TrainingRecipe.fit` (fitting) uses it when `distributed.nproc_per_node` is
more than 1, and the loop is data parallel there (`models.training`). Under `torchrun`
(`cbet_pipeline.torchrun`) the process group already exists and a fit trains as its rank.
"""

from __future__ import annotations

import pickle
import socket
import uuid
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import torch
import torch.distributed as dist
from torch.distributed.launcher.api import LaunchConfig, elastic_launch

from cbet_pipeline.configs import config_from_params
from cbet_pipeline.processes import die_with_parent

BACKENDS = ("auto", "gloo", "nccl")


@dataclass(frozen=True)
class DistributedConfig:
    """How many data-parallel workers train on this machine, and how they meet."""

    nproc_per_node: int = 1
    backend: str = "auto"  # gloo on the CPU, nccl with GPUs
    rdzv_endpoint: str = ""  # host:port of the c10d rendezvous; empty: a free loopback port
    max_restarts: int = 0  # whole-group restarts after a worker fails (each resumes the checkpoint)

    def __post_init__(self) -> None:
        if self.nproc_per_node < 1:
            raise ValueError(f"distributed.nproc_per_node must be at least 1, got {self.nproc_per_node}")
        if self.backend not in BACKENDS:
            raise ValueError(f"distributed.backend must be one of {BACKENDS}, got {self.backend!r}")

    @classmethod
    def from_params(cls, params: dict[str, Any] | None) -> DistributedConfig:
        """From the stage's `distributed` block (absent: one process); unknown keys are refused."""
        return config_from_params(cls, params or {})


def process_group_backend(backend: str = "auto") -> str:
    return ("nccl" if torch.cuda.is_available() else "gloo") if backend == "auto" else backend


def free_loopback_endpoint() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"127.0.0.1:{s.getsockname()[1]}"


def check_picklable(kwargs: dict[str, Any]) -> None:
    """Refuse, naming it, an argument that cannot reach a worker process."""
    for name, value in kwargs.items():
        try:
            pickle.dumps(value)
        except Exception as err:  # noqa: BLE001 - any pickling failure means the same thing here
            raise ValueError(f"{name} cannot be sent to the training workers ({err}); pass a module-level "
                             "function or a picklable object") from err  # fmt: skip


def _join_and_run(backend: str, function: Callable[..., Any], args: tuple) -> Any:
    """One worker: join the process group the launcher's environment describes, run."""
    die_with_parent()
    dist.init_process_group(process_group_backend(backend))
    try:
        return function(*args)
    finally:
        dist.destroy_process_group()


def run_data_parallel(function: Callable[..., Any], config: DistributedConfig, *args: Any) -> dict[int, Any]:
    """`function(*args)` in `nproc_per_node` fresh worker processes of one process group,
    started by torch's elastic launcher; {rank: what it returned}. A failed worker stops the
    group and raises torch's ChildFailedError (after `max_restarts` restarts)."""
    launch = LaunchConfig(
        min_nodes=1, max_nodes=1, nproc_per_node=config.nproc_per_node, run_id=f"cbet-{uuid.uuid4().hex[:8]}",
        rdzv_backend="c10d", rdzv_endpoint=config.rdzv_endpoint or free_loopback_endpoint(),
        max_restarts=config.max_restarts, monitor_interval=0.5, start_method="spawn",
    )  # fmt: skip
    return elastic_launch(launch, _join_and_run)(config.backend, function, args)
