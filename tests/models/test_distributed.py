"""Data-parallel training on PyTorch's DDP (gloo, 2 worker processes started by torch's
elastic launcher) against one process: same gradients, same weights, and resume after a kill."""

from __future__ import annotations

import os
import signal

import pytest
import torch
from torch.distributed.elastic.multiprocessing.errors import ChildFailedError

from cbet_pipeline.data.windows import split_arrays
from cbet_pipeline.distributed import DistributedConfig, run_data_parallel
from cbet_pipeline.fitting import TrainingRecipe
from cbet_pipeline.models.bins import fit_action_bins
from cbet_pipeline.models.cbet import CBeT, CBeTConfig
from cbet_pipeline.models.training import DataParallel, TrainingObjective
from cbet_pipeline.models.training_data import build_training_data
from tests.models.test_windows_and_bins import make_tables

TWO = DistributedConfig(nproc_per_node=2, backend="gloo")
ONE = DistributedConfig()
# dropout off and goals at the episode's end: a rank's batch is then exactly its slice of the global batch
RECIPE = TrainingRecipe(
    model={"window": 3, "goal_length": 2, "n_layer": 1, "n_head": 2, "n_embd": 16, "dropout": 0.0,
           "offset_loss_scale": 1.0, "goal_keep": [0, 1]},
    optimization={"epochs": 3, "batch_size": 8, "lr": 1e-3, "validation_batches": 2, "num_threads": 1},
    goal_rule="episode_end",
)  # fmt: skip


@pytest.fixture(scope="module")
def play():
    steps, episodes = make_tables()
    centers = fit_action_bins(split_arrays(steps, episodes, "train")["actions"], k=4).centers
    return steps, episodes, centers


def _gradients(steps, episodes, centers, batch: list[int]) -> dict[str, torch.Tensor]:
    """The gradients of one global batch, in this process or as one rank of a group."""
    torch.manual_seed(0)
    data = build_training_data(steps, episodes, centers, window=3, goal_length=2, goal_rule="episode_end",
                               goal_keep=[0, 1])  # fmt: skip
    model = CBeT(CBeTConfig(obs_dim=data.train.obs_dim, action_dim=2, n_bins=len(centers), **RECIPE.model))
    parallel = DataParallel.current()
    objective = TrainingObjective(model)
    if parallel.world_size > 1:
        objective = torch.nn.parallel.DistributedDataParallel(objective)
    idx = torch.tensor(batch)
    local = parallel.shard(idx)
    losses = objective(data.train.batch(local), torch.from_numpy(centers))
    (losses["loss"] * len(local) * parallel.world_size / len(idx)).backward()
    return {name: p.grad.clone() for name, p in model.named_parameters()}


@pytest.mark.slow
def test_two_ranks_give_the_gradients_of_one_process(play):
    batch = [0, 5, 9, 14, 20, 33, 41]  # 7 windows: slices of 4 and 3, weighted to the global mean
    alone = _gradients(*play, batch)
    ranks = run_data_parallel(_gradients, TWO, *play, batch)
    for name, grad in alone.items():
        torch.testing.assert_close(ranks[0][name], grad, rtol=0, atol=1e-5, msg=name)
        torch.testing.assert_close(ranks[1][name], ranks[0][name], rtol=0, atol=0, msg=name)  # all-reduced


class KillRankZeroAfterEpoch:
    """An epoch hook that SIGKILLs rank 0 right after `epoch`'s checkpoint is written."""

    def __init__(self, epoch: int):
        self.epoch = epoch

    def __call__(self, epoch: int, record: dict) -> None:
        if epoch == self.epoch:
            os.kill(os.getpid(), signal.SIGKILL)


@pytest.mark.slow
def test_two_ranks_train_the_weights_of_one_process_and_resume_after_a_kill(play, tmp_path):
    steps, episodes, centers = play
    alone = RECIPE.fit(steps, episodes, centers, distributed=ONE)
    parallel = RECIPE.fit(steps, episodes, centers, distributed=TWO)
    assert parallel.result.world_size == 2 and parallel.data is None
    assert len(parallel.result.history) == 3 and "validation_loss" in parallel.result.history[-1]
    for (name, a), b in zip(
        alone.policy.model.state_dict().items(), parallel.policy.model.state_dict().values()
    ):
        torch.testing.assert_close(b, a, rtol=0, atol=1e-5, msg=name)
    # the global batch means, as one process logs
    for a, b in zip(alone.result.history, parallel.result.history):
        assert b["train_loss"] == pytest.approx(a["train_loss"], rel=1e-5)

    checkpoint = tmp_path / "checkpoint.pt"
    with pytest.raises(ChildFailedError):
        RECIPE.fit(steps, episodes, centers, distributed=TWO, checkpoint_path=checkpoint,
                   on_epoch_end=KillRankZeroAfterEpoch(1))  # fmt: skip
    assert torch.load(checkpoint, weights_only=True)["epoch"] == 1
    resumed = RECIPE.fit(steps, episodes, centers, distributed=TWO, checkpoint_path=checkpoint)
    assert resumed.result.resumed_from_epoch == 2
    for (name, a), b in zip(
        parallel.policy.model.state_dict().items(), resumed.policy.model.state_dict().values()
    ):
        torch.testing.assert_close(b, a, rtol=0, atol=1e-6, msg=name)


def test_a_hook_that_cannot_reach_the_workers_is_refused(play):
    with pytest.raises(ValueError, match="on_epoch_end cannot be sent to the training workers"):
        RECIPE.fit(*play, distributed=TWO, on_epoch_end=lambda epoch, record: None)
