"""Data-parallel training on PyTorch's own engines: DistributedDataParallel over gloo (CPU) or
NCCL (GPU), workers started by torch's elastic launcher, the one `torchrun` uses.

The train stage calls `fit_recipe`: with `distributed.nproc_per_node: 1` it trains in the
`kedro run` process, with N it starts N workers on this machine, each running the same
`TrainingRecipe.fit` inside a process group (the loop is data parallel there:
`models.training`), and returns rank 0's policy. Already inside a process group (under
`torchrun`, `cbet_pipeline.torchrun`), it trains as this process's rank.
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
from cbet_pipeline.fitting import FittedPolicy, TrainingRecipe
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


def _check_picklable(fit_kwargs: dict[str, Any]) -> None:
    for name, value in fit_kwargs.items():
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


def _fit_rank(recipe: TrainingRecipe, args: tuple, fit_kwargs: dict[str, Any]) -> FittedPolicy | None:
    """One rank's share of the fit; rank 0 hands the policy back (the others nothing)."""
    fitted = recipe.fit(*args, **fit_kwargs)
    return FittedPolicy(fitted.policy, fitted.result, None) if dist.get_rank() == 0 else None


def fit_recipe(recipe: TrainingRecipe, distributed: DistributedConfig, steps, episodes, bin_centers,
               **fit_kwargs: Any) -> FittedPolicy:  # fmt: skip
    """`recipe.fit(...)` in this process, or data parallel over `nproc_per_node` workers
    started by torch's elastic launcher. Hooks in `fit_kwargs` must then be picklable."""
    if distributed.nproc_per_node == 1 or (dist.is_available() and dist.is_initialized()):
        return recipe.fit(steps, episodes, bin_centers, **fit_kwargs)
    _check_picklable(fit_kwargs)
    return run_data_parallel(_fit_rank, distributed, recipe, (steps, episodes, bin_centers), fit_kwargs)[0]
