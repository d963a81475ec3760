"""Benchmarks of the Table 3 baselines that learn from rewards or energies (WGCSL, GoFAR, C-IBC):
`python -m benchmarks.baselines --dataset blockpush --envs 100 --ibc-samples 1024 16384`.

Prints, per method, the policy's batched `act_batch` over `--envs` environments in env steps per
second (the policy's share of a rollout step alone, no simulator: the issue's >= 1,000 env
steps/s on block push is this number), and training samples per second of the full step
(sampling, forward, backward, AdamW) on random play of the dataset's sizes. Networks have fresh
weights: their cost does not depend on what they learnt. C-IBC's act is its derivative-free
optimiser, batched over environments, at each `--ibc-samples` count.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch

from cbet_pipeline.data.windows import Normalizer, ObservationProcessor, WindowSampler
from cbet_pipeline.envs.registry import dataset_description
from cbet_pipeline.fitting import TrainingRecipe
from cbet_pipeline.models.registry import ARCHITECTURES
from cbet_pipeline.models.training import TrainConfig, make_optimizer, training_step
from cbet_pipeline.models.training_data import TrainingData
from cbet_pipeline.policy import Policy

EPISODES, EPISODE_LENGTH = 200, 150  # random play the training bench samples from


def _play(state_dim: int, action_dim: int, goal_rule: str, window: int, first_frame: bool) -> TrainingData:
    rng = np.random.default_rng(0)
    rows = EPISODES * EPISODE_LENGTH
    states = rng.normal(size=(rows, state_dim)).astype(np.float32)
    actions = rng.uniform(-0.02, 0.02, (rows, action_dim)).astype(np.float32)
    normalizer = Normalizer.fit(states)
    sampler = WindowSampler(
        states, actions, np.arange(EPISODES) * EPISODE_LENGTH, np.full(EPISODES, EPISODE_LENGTH),
        window, 1, ObservationProcessor(normalizer), np.zeros((1, action_dim), np.float32), goal_rule,
        first_frame=first_frame,
    )  # fmt: skip
    return TrainingData(sampler, None, normalizer, "bench")


def _model(architecture: str, dataset: str, **params) -> tuple[torch.nn.Module, TrainingData]:
    task = dataset_description(dataset)
    config_cls, net_cls = ARCHITECTURES[architecture]
    params = TrainingRecipe(architecture=architecture, model=params).for_dataset(task).model
    goal_rule = "episode_end" if architecture == "gofar" else "random_future"
    config = config_cls(obs_dim=task.state_dim, action_dim=task.action_dim, **params)
    data = _play(
        task.state_dim,
        task.action_dim,
        goal_rule,
        config.window,
        getattr(net_cls, "reads_first_frame", False),
    )
    config = config.fitted_to(data, float(EPISODE_LENGTH))
    torch.manual_seed(0)
    return net_cls(config), data


def act_env_steps_per_s(architecture: str, dataset: str, envs: int, steps: int = 20, **params) -> float:
    """Env steps/s of the policy's batched act over `envs` environments."""
    model, data = _model(architecture, dataset, **params)
    policy = Policy(model, data.normalizer, np.zeros((1, model.config.action_dim), np.float32), seed=0)
    rng = np.random.default_rng(1)
    obs = rng.normal(size=(envs, model.config.obs_dim)).astype(np.float32)
    goals = rng.normal(size=(envs, 1, model.config.obs_dim)).astype(np.float32)
    policy.act_batch(obs, goals)
    t0 = time.perf_counter()
    for _ in range(steps):
        policy.act_batch(obs, goals)
    return envs * steps / (time.perf_counter() - t0)


def train_samples_per_s(
    architecture: str, dataset: str, batch_size: int = 256, steps: int = 30, **params
) -> float:
    model, data = _model(architecture, dataset, **params)
    config = TrainConfig(batch_size=batch_size, lr=1e-3)
    optimizer = make_optimizer(model, config)
    generator = torch.Generator().manual_seed(0)
    centers = torch.zeros(1, model.config.action_dim)

    def step() -> None:
        idx = torch.randint(len(data.train), (batch_size,), generator=generator)
        training_step(model, optimizer, data.train, idx, centers, config.grad_clip, generator)

    for _ in range(3):
        step()
    t0 = time.perf_counter()
    for _ in range(steps):
        step()
    return batch_size * steps / (time.perf_counter() - t0)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.baselines", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    parser.add_argument("--dataset", default="blockpush")
    parser.add_argument("--envs", type=int, default=100)
    parser.add_argument("--ibc-samples", type=int, nargs="+", default=[256, 1024, 16384])
    parser.add_argument(
        "--ibc-envs", type=int, default=4, help="envs of C-IBC's act at 16,384 samples and more"
    )
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    print(f"dataset={args.dataset} envs={args.envs} threads={args.threads}")
    runs = [("wgcsl", {}), ("gofar", {}), *(("ibc", {"inference_samples": n}) for n in args.ibc_samples)]
    for architecture, params in runs:
        label = architecture + "".join(f" {k}={v}" for k, v in params.items())
        many = params.get("inference_samples", 0) > 4096  # compute-bound: fewer envs give the same rate
        envs, steps = (args.ibc_envs, 3) if many else (args.envs, 10)
        rate = act_env_steps_per_s(architecture, args.dataset, envs, steps, **params)
        print(f"{label}: act_env_steps_per_s={rate:.1f} (envs={envs})")
    for architecture in ("wgcsl", "gofar", "ibc"):
        print(
            f"{architecture}: train_samples_per_s={train_samples_per_s(architecture, args.dataset):.0f} (batch 256)"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
