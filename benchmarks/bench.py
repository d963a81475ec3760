"""Benchmarks that print numbers: `python -m benchmarks.bench train-step --shape blockpush`,
`python -m benchmarks.bench byol --precision auto`.

train-step times the full C-BeT training step: batch sampling from in-memory arrays with the
project's window sampler (windows, future goals, bins), forward, backward, gradient clipping and
the AdamW update (batch 64), at the paper's block-push model, the paper's kitchen model
(`kitchen`: 89-D recorded states of which 30 are seen, goals relabelled from the future of
400 episodes of 410 steps) or the default kitchen model (`kitchen-default`). Reference on this
2-core machine: the authors' model, timed in the same process by benchmarks/authors_cbet.py
(their code from a checkout of theirs, never copied here), never a constant.

byol times the encode stage's two hot loops on random frames: BYOL training steps (two fresh
augmented views per image through the online and target ResNet-18s, AdamW, EMA) and
embedding frames with the online backbone in eval mode, in images per second.

visual-train-step times the default visual policy's training step: windows and goals gathered
with each camera's cached float16 feature map (layer4, 512 x 3 x 3 at 96 px), the keypoint
heads, the C-BeT trunk, backward and AdamW. visual-eval times goal-conditioned rollouts of a
keypoint visual policy in the block-push simulator, in env steps per second: both cameras
rendered every step, each frame through its ResNet-18 to the map stage and its keypoint head.
layer4-finetune-step times fine-tuning ResNet-18's last stage on cached layer3 maps.
policy-act times the kitchen policy's batched act_batch alone (no simulator), in ms per step.
kitchen-eval times kitchen rollouts in the evaluate stage's env pool, in env steps per second,
with a C-BeT policy batched over all envs in the loop and with no policy at all (the physics
ceiling).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import numpy as np
import torch
import torch.distributed as dist
from torch.nn.parallel import DistributedDataParallel

from cbet_pipeline.data.windows import Normalizer, ObservationProcessor, WindowSampler
from cbet_pipeline.distributed import DistributedConfig, run_data_parallel
from cbet_pipeline.encoders.byol import (
    BYOL,
    BYOLConfig,
    BYOLTrainConfig,
    embed_frames,
    resnet18_backbone,
    train_byol,
)
from cbet_pipeline.encoders.features import VisualEncoder, VisualObservationConfig
from cbet_pipeline.envs.registry import dataset_description
from cbet_pipeline.envs.task import Simulator
from cbet_pipeline.evaluation.goals import GoalSet
from cbet_pipeline.evaluation.rollout import run_rollouts
from cbet_pipeline.models.cbet import CBeT, CBeTConfig
from cbet_pipeline.models.keypoint_cbet import KeypointCBeT, KeypointCBeTConfig
from cbet_pipeline.models.training import (
    DataParallel,
    TrainConfig,
    TrainingObjective,
    make_optimizer,
    training_step,
)
from cbet_pipeline.models.training_data import keypoint_normalizer
from cbet_pipeline.policy import Policy, VisualPolicy
from cbet_pipeline.precision import PRECISIONS, resolve_precision

_KITCHEN = dict(
    obs_dim=89,
    action_dim=9,
    n_bins=64,
    window=10,
    goal_length=10,
    offset_loss_scale=1e3,
    obs_keep=list(range(30)),
    goal_keep=list(range(30)),
)  # the recorded 89-D state, 30 of it seen
SHAPES = {
    # obs_dim, action_dim, bins, window, goal, layers, heads, width
    "blockpush": dict(
        obs_dim=16,
        action_dim=2,
        n_bins=24,
        window=5,
        goal_length=3,
        n_layer=4,
        n_head=4,
        n_embd=72,
        offset_loss_scale=1e5,
    ),
    "kitchen": dict(**_KITCHEN, n_layer=6, n_head=6, n_embd=120),  # the paper's kitchen model
    "kitchen-default": dict(**_KITCHEN, n_layer=4, n_head=4, n_embd=96),  # parameters_train.yml's
}
# the sampler's data: episodes x steps, and how goals are drawn (kitchen: relabelled from the future)
SAMPLER_DATA = {
    "blockpush": (500, 120, "episode_end"),
    "kitchen": (400, 410, "random_future"),
    "kitchen-default": (400, 410, "random_future"),
}


def _train_step_setup(shape: str) -> tuple[WindowSampler, CBeT, torch.Tensor]:
    """The train-step bench's sampler (random play of the shape's size) and model."""
    cfg = CBeTConfig(**SHAPES[shape])
    episodes, episode_length, goal_rule = SAMPLER_DATA[shape]
    rng = np.random.default_rng(0)
    n = episodes * episode_length
    states = rng.normal(size=(n, cfg.obs_dim)).astype(np.float32)
    actions = rng.normal(size=(n, cfg.action_dim)).astype(np.float32)
    first_row = np.arange(episodes) * episode_length
    length = np.full(episodes, episode_length)
    centers = rng.normal(size=(cfg.n_bins, cfg.action_dim)).astype(np.float32)
    processor = ObservationProcessor(Normalizer.fit(states), cfg.obs_keep, cfg.goal_keep)
    sampler = WindowSampler(states, actions, first_row, length, cfg.window, cfg.goal_length, processor, centers,
                            goal_rule)  # fmt: skip
    torch.manual_seed(0)
    return sampler, CBeT(cfg), torch.from_numpy(centers)


def bench_train_step(shape: str, batch_size: int = 64, steps: int = 200, warmup: int = 20,
                     threads: int = 2) -> float:  # fmt: skip
    """Samples/s of the full training step in this process; inside a process group, the global
    batch's samples/s of data-parallel steps (each rank its slice, DDP all-reducing)."""
    torch.set_num_threads(threads)
    parallel = DataParallel.current()
    sampler, model, centers = _train_step_setup(shape)
    optimizer = make_optimizer(model, TrainConfig())
    objective = None if parallel.world_size == 1 else DistributedDataParallel(TrainingObjective(model))
    g = torch.Generator().manual_seed(0)  # the same global batches on every rank
    for i in range(warmup + steps):
        if i == warmup:
            if parallel.world_size > 1:
                dist.barrier()
            t0 = time.perf_counter()
        idx = torch.randint(len(sampler), (batch_size,), generator=g)
        local = parallel.shard(idx)
        training_step(model, optimizer, sampler, local, centers, 1.0, g, objective,
                      parallel.loss_scale(len(local), len(idx)))  # fmt: skip
    return steps * batch_size / (time.perf_counter() - t0)


def profile_train_step(shape: str, batch_size: int = 64, steps: int = 20, warmup: int = 20, threads: int = 2,
                       rows: int = 15) -> str:  # fmt: skip
    """The PyTorch profiler's table (ops by self CPU time) of `steps` training steps of the bench:
    where the step's time goes, op by op (the sampler's gathers, the matmuls, attention, ...)."""
    torch.set_num_threads(threads)
    sampler, model, centers = _train_step_setup(shape)
    optimizer = make_optimizer(model, TrainConfig())
    g = torch.Generator().manual_seed(0)

    def step() -> None:
        training_step(model, optimizer, sampler, torch.randint(len(sampler), (batch_size,), generator=g), centers,
                      1.0, g)  # fmt: skip

    for _ in range(warmup):
        step()
    with torch.profiler.profile(activities=[torch.profiler.ProfilerActivity.CPU]) as prof:
        for _ in range(steps):
            step()
    return prof.key_averages().table(sort_by="self_cpu_time_total", row_limit=rows)


def _data_parallel_rank(shape: str, batch_size: int, steps: int, threads: int) -> dict[str, float]:
    """One rank of the ddp bench: data-parallel steps, then the all-reduce of one step's
    gradients (all parameters, one flat tensor) on its own."""
    samples_per_s = bench_train_step(shape, batch_size, steps, threads=threads)
    flat = torch.zeros(sum(p.numel() for p in CBeT(CBeTConfig(**SHAPES[shape])).parameters()))
    dist.barrier()
    t0 = time.perf_counter()
    for _ in range(50):
        dist.all_reduce(flat)
    return {"samples_per_s": samples_per_s, "allreduce_ms": (time.perf_counter() - t0) / 50 * 1000,
            "parameters": float(flat.numel())}  # fmt: skip


def bench_data_parallel(shape: str, nproc: int, batch_size: int = 64, steps: int = 200,
                        threads: int = 1) -> dict[str, float]:  # fmt: skip
    """Global samples/s of `nproc` gloo DDP workers (torch's elastic launcher) and the
    all-reduce time per step; one process trains without a process group."""
    if nproc == 1:
        return {
            "samples_per_s": bench_train_step(shape, batch_size, steps, threads=threads),
            "allreduce_ms": 0.0,
        }
    return run_data_parallel(_data_parallel_rank, DistributedConfig(nproc_per_node=nproc, backend="gloo"), shape,
                             batch_size, steps, threads)[0]  # fmt: skip


BUSY_LOOP = "while True: pass"  # one ordinary busy process at normal priority


@contextmanager
def busy_processes(count: int = 1) -> Iterator[list[subprocess.Popen]]:
    """Competing processes, each keeping one core busy, for as long as the block runs."""
    competitors = [subprocess.Popen([sys.executable, "-c", BUSY_LOOP]) for _ in range(count)]
    try:
        time.sleep(0.5)  # running before the timed loop starts
        yield competitors
    finally:
        for competitor in competitors:
            competitor.kill()
            competitor.wait()


def alone_and_beside_busy(measure: Callable[[], float], competitors: int = 1) -> tuple[float, float]:
    """`measure()` alone, then again beside `competitors` busy processes it starts and stops."""
    alone = measure()
    with busy_processes(competitors):
        beside = measure()
    return alone, beside


def bench_byol(
    image_size: int = 96, batch_size: int = 64, steps: int = 10, precision: str = "auto", threads: int = 2
) -> tuple[float, float]:
    """(BYOL training images/s, embedding images/s) on random uint8 frames."""
    torch.set_num_threads(threads)
    frames = np.random.default_rng(0).integers(0, 256, (max(4 * batch_size, 512), image_size, image_size, 3),
                                               dtype=np.uint8)  # fmt: skip
    model = BYOL(BYOLConfig(image_size=image_size, precision=precision))
    train_byol(model, frames, BYOLTrainConfig(steps=2, batch_size=batch_size, num_threads=threads))  # warm-up
    t0 = time.perf_counter()
    train_byol(model, frames, BYOLTrainConfig(steps=steps, batch_size=batch_size, num_threads=threads))
    train_ips = steps * batch_size / (time.perf_counter() - t0)
    embed_frames(model.online_backbone, frames[:256], precision=precision, show_progress=False)
    t0 = time.perf_counter()
    embed_frames(model.online_backbone, frames, precision=precision, show_progress=False)
    return train_ips, len(frames) / (time.perf_counter() - t0)


VISUAL_TRUNK = dict(
    n_bins=24,
    window=5,
    goal_length=3,
    n_layer=4,
    n_head=4,
    n_embd=72,
    offset_loss_scale=1e5,
    head_precision="auto",
)  # conf/keypoints/parameters_train_visual.yml
CAMERAS = ("overhead", "front")


def _keypoint_model(map_shape: tuple[int, int, int], keypoints: int, low_dim: int, **extra) -> KeypointCBeT:
    return KeypointCBeT(KeypointCBeTConfig.for_maps(list(CAMERAS), list(map_shape), low_dim, 2, keypoints=keypoints,
                                                    **VISUAL_TRUNK, **extra))  # fmt: skip


def bench_visual_train_step(batch_size: int = 64, steps: int = 100, warmup: int = 10, threads: int = 2,
                            episodes: int = 450, episode_length: int = 110, keypoints: int = 32,
                            map_shape: tuple[int, int, int] = (512, 3, 3), **model_extra) -> float:  # fmt: skip
    """Samples/s of the keypoint C-BeT's training step on cached float16 maps of two cameras."""
    torch.set_num_threads(threads)
    rng = np.random.default_rng(0)
    n, low_dim = episodes * episode_length, 128
    low = rng.normal(size=(n, low_dim)).astype(np.float32)
    maps = {c: rng.random((n, *map_shape), dtype=np.float32).astype(np.float16) for c in CAMERAS}
    actions = rng.normal(size=(n, 2)).astype(np.float32)
    centers = rng.normal(size=(VISUAL_TRUNK["n_bins"], 2)).astype(np.float32)
    sampler = WindowSampler(low, actions, np.arange(episodes) * episode_length, np.full(episodes, episode_length),
                            VISUAL_TRUNK["window"], VISUAL_TRUNK["goal_length"], ObservationProcessor(Normalizer.fit(low)), centers,
                            maps=maps)  # fmt: skip
    model = _keypoint_model(map_shape, keypoints, low_dim, **model_extra).train()
    optimizer = make_optimizer(model, TrainConfig())
    centers_t, g = torch.from_numpy(centers), torch.Generator().manual_seed(0)
    for i in range(warmup + steps):
        if i == warmup:
            t0 = time.perf_counter()
        idx = torch.randint(len(sampler), (batch_size,), generator=g)
        training_step(model, optimizer, sampler, idx, centers_t, 1.0, g)
    return steps * batch_size / (time.perf_counter() - t0)


def bench_layer4_finetune_step(batch_size: int = 64, steps: int = 5, precision: str = "auto",
                               threads: int = 2) -> float:  # fmt: skip
    """Seconds per training step of the keypoint C-BeT with a trainable layer4 per camera on
    cached layer3 maps (256 x 6 x 6 at 96 px), two cameras, every window and goal frame
    through layer4 (issue 11, item 4; `studies.layer4_finetune`)."""
    samples_per_s = bench_visual_train_step(batch_size, steps, warmup=1, threads=threads, episodes=40,
                                            map_shape=(256, 6, 6), trainable_stage="layer4",
                                            stage_precision=precision, map_shift=0.25)  # fmt: skip
    return batch_size / samples_per_s


def bench_visual_eval(envs: int = 20, max_steps: int = 60, image_size: int = 96, keypoints: int = 32,
                      workers: int = 2, threads: int = 2) -> float:  # fmt: skip
    """Env steps/s of visual rollouts: rendering, encoding to the map stage, keypoints, C-BeT."""
    torch.set_num_threads(threads)
    torch.manual_seed(0)
    config = VisualObservationConfig(cameras=CAMERAS, proprio_repeat=32, map_stage="layer4")
    byol = BYOLConfig(image_size=image_size)
    encoder = VisualEncoder({c: resnet18_backbone() for c in CAMERAS}, {c: byol for c in CAMERAS}, config)
    side = -(-image_size // 32)  # layer4's stride is 32
    model = _keypoint_model((512, side, side), keypoints, config.proprio_dim)
    low = Normalizer(np.zeros(config.proprio_dim, np.float32), np.ones(config.proprio_dim, np.float32))
    centers = np.random.default_rng(0).normal(0, 0.01, (VISUAL_TRUNK["n_bins"], 2)).astype(np.float32)
    policy = VisualPolicy(
        Policy(model, keypoint_normalizer(model.config.keypoint_dim, low), centers, seed=0), encoder
    )
    task = dataset_description("blockpush")
    OBS_DIM = task.state_dim  # noqa: N806
    k = envs // 2
    goals = GoalSet("bench", np.arange(k), [f"bench_{i}" for i in range(k)], np.arange(k),
                    np.zeros((k, VISUAL_TRUNK["goal_length"], OBS_DIM), np.float32), np.tile([[0, 1]], (k, 1)),
                    np.zeros(k), np.zeros((k, OBS_DIM), np.float32))  # fmt: skip
    goal_obs = np.zeros((k, VISUAL_TRUNK["goal_length"], policy.obs_dim), np.float32)
    result = run_rollouts(policy, goals, task, rollouts_per_goal=2, max_steps=max_steps, workers=workers,
                          camera_size=image_size, goal_observations=goal_obs, progress=False)  # fmt: skip
    return result.env_steps_per_s


class _HoldPolicy:
    """No network: every env gets a zero action (what the env's physics alone costs in the pool)."""

    goal_length, conditioning, label_dim, cameras = 10, "goal", 0, ()

    def seed(self, seed: int) -> None: ...

    def reset(self, num_envs: int = 1) -> None: ...

    def act_batch(self, observations, goals=None, labels=None, images=None, active=None):
        return np.zeros((len(observations), 9), np.float32)


def _kitchen_policy(shape: str) -> Policy:
    """A C-BeT policy of `shape` with fresh weights, unit normaliser and random bins (9-D actions)."""
    torch.manual_seed(0)
    cfg = CBeTConfig(**SHAPES[shape])
    rng = np.random.default_rng(0)
    normalizer = Normalizer(np.zeros(cfg.obs_dim, np.float32), np.ones(cfg.obs_dim, np.float32))
    return Policy(CBeT(cfg), normalizer, rng.uniform(-0.2, 0.2, (cfg.n_bins, 9)).astype(np.float32), seed=0)


def bench_policy_act(shape: str = "kitchen-default", envs: int = 100, steps: int = 100, rounds: int = 5,
                     threads: int = 2) -> list[float]:  # fmt: skip
    """Milliseconds per batched `act_batch` over `envs` envs, per round of `steps` calls: the
    policy's part of a rollout step without the simulator beside it."""
    torch.set_num_threads(threads)
    policy = _kitchen_policy(shape)
    rng = np.random.default_rng(1)
    cfg = policy.config
    obs = rng.normal(size=(envs, cfg.obs_dim)).astype(np.float32)
    goals = rng.normal(size=(envs, cfg.goal_length, cfg.obs_dim)).astype(np.float32)
    active = np.ones(envs, bool)
    for _ in range(20):
        policy.act_batch(obs, goals, active=active)
    times = []
    for _ in range(rounds):
        t0 = time.perf_counter()
        for _ in range(steps):
            policy.act_batch(obs, goals, active=active)
        times.append(1000 * (time.perf_counter() - t0) / steps)
    return times


def bench_kitchen_eval(envs: int = 100, max_steps: int = 200, workers: int = 2, threads: int = 2,
                       shape: str = "kitchen-default", videos: int = 0) -> tuple[float, float, float, float]:  # fmt: skip
    """(env steps/s with a C-BeT policy of `shape` in the loop, env steps/s with no policy, the
    share of the policy run's wall time spent in the policy, one env's steps/s in this process)
    of kitchen rollouts in the evaluate stage's env pool (state-based), `videos` of them filmed
    at 128 px as the evaluate stage films them. One env alone, times the workers (one per core),
    is the most the pool could step with no policy and no messages at all."""
    torch.set_num_threads(threads)
    task = dataset_description("kitchen")
    one_env = _one_env_steps_per_s(task.simulator)
    policy = _kitchen_policy(shape)
    cfg = policy.config
    k = envs // 2
    goals = GoalSet("bench", np.arange(k), [f"bench_{i}" for i in range(k)], np.arange(k),
                    np.zeros((k, cfg.goal_length, cfg.obs_dim), np.float32), np.zeros((k, 7), np.int64),
                    np.full(k, -1), np.zeros((k, cfg.obs_dim), np.float32))  # fmt: skip
    results = []
    with tempfile.TemporaryDirectory() as video_dir:
        for actor in (policy, _HoldPolicy()):
            results.append(run_rollouts(actor, goals, task, rollouts_per_goal=2, max_steps=max_steps, workers=workers,
                                        record_video_for=videos, camera_size=128, video_dir=video_dir,
                                        progress=False))  # fmt: skip
    return (
        results[0].env_steps_per_s,
        results[1].env_steps_per_s,
        results[0].policy_s / results[0].wall_s,
        one_env,
    )


def _one_env_steps_per_s(simulator: Simulator, steps: int = 400) -> float:
    """Zero actions (the kitchen's 9) through one env of `simulator` in this process, after 20 warm-up steps."""
    env = simulator.make_env(128, (), steps + 20)
    try:
        env.reset(seed=0)
        action = np.zeros(9, np.float64)
        for _ in range(20):
            env.step(action)
        t0 = time.perf_counter()
        for _ in range(steps):
            env.step(action)
        return steps / (time.perf_counter() - t0)
    finally:
        env.close()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m benchmarks.bench",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = parser.add_subparsers(dest="bench", required=True)
    ts = sub.add_parser("train-step", help="full C-BeT training step, data loading included")
    ts.add_argument("--shape", choices=sorted(SHAPES), default="blockpush")
    ts.add_argument("--batch-size", type=int, default=64)
    ts.add_argument("--steps", type=int, default=200)
    ts.add_argument("--threads", type=int, default=2)
    ts.add_argument(
        "--beside-busy",
        action="store_true",
        help=f"also time it beside busy processes (python -c {BUSY_LOOP!r}) started by the bench",
    )
    ts.add_argument("--competitors", type=int, default=1, help="how many busy processes with --beside-busy")
    ts.add_argument(
        "--profile", action="store_true", help="also print the PyTorch profiler's table of 20 steps"
    )
    dp = sub.add_parser(
        "ddp", help="data-parallel train steps: global samples/s per process count, all-reduce cost"
    )
    dp.add_argument("--shape", choices=sorted(SHAPES), default="blockpush")
    dp.add_argument("--nproc", type=int, nargs="+", default=[1, 2])
    dp.add_argument("--batch-size", type=int, default=64)
    dp.add_argument("--steps", type=int, default=200)
    dp.add_argument("--threads", type=int, default=1, help="torch threads per process")
    by = sub.add_parser("byol", help="BYOL training and frame embedding throughput (ResNet-18)")
    by.add_argument("--image-size", type=int, default=96)
    by.add_argument("--batch-size", type=int, default=64)
    by.add_argument("--steps", type=int, default=10)
    by.add_argument("--precision", choices=PRECISIONS, default="auto")
    by.add_argument("--threads", type=int, default=2)
    vt = sub.add_parser(
        "visual-train-step", help="keypoint visual C-BeT training step on cached feature maps"
    )
    vt.add_argument("--batch-size", type=int, default=64)
    vt.add_argument("--steps", type=int, default=100)
    vt.add_argument("--keypoints", type=int, default=32)
    vt.add_argument("--threads", type=int, default=2)
    ft = sub.add_parser(
        "layer4-finetune-step", help="seconds per step of fine-tuning layer4 on cached layer3 maps"
    )
    ft.add_argument("--batch-size", type=int, default=64)
    ft.add_argument("--steps", type=int, default=5)
    ft.add_argument("--precision", choices=PRECISIONS, default="auto")
    ft.add_argument("--threads", type=int, default=2)
    ve = sub.add_parser("visual-eval", help="visual rollouts: rendering + encoding + policy, env steps/s")
    ve.add_argument("--envs", type=int, default=20)
    ve.add_argument("--max-steps", type=int, default=60)
    ve.add_argument("--image-size", type=int, default=96)
    ve.add_argument("--workers", type=int, default=2)
    ve.add_argument("--threads", type=int, default=2)
    ke = sub.add_parser(
        "kitchen-eval", help="kitchen rollouts with a C-BeT policy in the loop vs physics alone"
    )
    ke.add_argument("--envs", type=int, default=100)
    ke.add_argument("--max-steps", type=int, default=200)
    ke.add_argument("--workers", type=int, default=2)
    ke.add_argument("--threads", type=int, default=2)
    ke.add_argument("--shape", choices=["kitchen", "kitchen-default"], default="kitchen-default")
    ke.add_argument(
        "--videos", type=int, default=0, help="rollouts filmed at 128 px (the evaluate stage films 2)"
    )
    pa = sub.add_parser(
        "policy-act", help="ms per batched act_batch of a kitchen-sized C-BeT policy, no simulator"
    )
    pa.add_argument("--envs", type=int, default=100)
    pa.add_argument("--steps", type=int, default=100)
    pa.add_argument("--rounds", type=int, default=5)
    pa.add_argument("--threads", type=int, default=2)
    pa.add_argument("--shape", choices=["kitchen", "kitchen-default"], default="kitchen-default")
    args = parser.parse_args(argv)
    if args.bench == "ddp":
        print(
            f"shape={args.shape} global_batch={args.batch_size} threads_per_process={args.threads} backend=gloo"
        )
        for nproc in args.nproc:
            result = bench_data_parallel(args.shape, nproc, args.batch_size, args.steps, args.threads)
            step_ms = 1000 * args.batch_size / result["samples_per_s"]
            print(f"nproc={nproc} samples_per_s={result['samples_per_s']:.0f} step_ms={step_ms:.1f} "
                  f"allreduce_ms={result['allreduce_ms']:.2f}")  # fmt: skip
    if args.bench == "kitchen-eval":
        with_policy, physics, policy_share, one_env = bench_kitchen_eval(args.envs, args.max_steps, args.workers, args.threads,
                                                                args.shape, args.videos)  # fmt: skip
        print(f"envs={args.envs} max_steps={args.max_steps} workers={args.workers} policy={args.shape} "
              f"videos={args.videos}")  # fmt: skip
        print(f"kitchen_eval_env_steps_per_s={with_policy:.0f}")
        print(f"physics_only_env_steps_per_s={physics:.0f}")
        print(f"fraction_of_physics_only={with_policy / physics:.2f}")
        print(f"policy_share_of_wall_time={policy_share:.2f}")
        ceiling = one_env * min(args.workers, os.cpu_count() or 1)
        print(f"one_env_steps_per_s={one_env:.0f} ceiling_env_steps_per_s={ceiling:.0f} "
              f"(one env alone x workers, at most one per core)")  # fmt: skip
    if args.bench == "policy-act":
        times = bench_policy_act(args.shape, args.envs, args.steps, args.rounds, args.threads)
        print(f"envs={args.envs} policy={args.shape} threads={args.threads} rounds of {args.steps} calls")
        print("act_batch_ms_per_step=" + " ".join(f"{t:.2f}" for t in times))
    if args.bench == "visual-train-step":
        sps = bench_visual_train_step(
            args.batch_size, args.steps, threads=args.threads, keypoints=args.keypoints
        )
        print(
            f"batch={args.batch_size} keypoints={args.keypoints} maps=2 x 512x3x3 float16 threads={args.threads}"
        )
        print(f"visual_train_samples_per_s={sps:.0f}")
    if args.bench == "layer4-finetune-step":
        seconds = bench_layer4_finetune_step(args.batch_size, steps=args.steps, precision=args.precision,
                                             threads=args.threads)  # fmt: skip
        print(
            f"batch={args.batch_size} frames/sample=8 cameras=2 precision={resolve_precision(args.precision)} "
            f"threads={args.threads}"
        )
        print(f"layer4_finetune_s_per_step={seconds:.2f}")
    if args.bench == "visual-eval":
        eps = bench_visual_eval(
            args.envs, args.max_steps, args.image_size, workers=args.workers, threads=args.threads
        )
        print(
            f"envs={args.envs} max_steps={args.max_steps} image_size={args.image_size} workers={args.workers}"
        )
        print(f"visual_eval_env_steps_per_s={eps:.1f}")
    if args.bench == "byol":
        train_ips, embed_ips = bench_byol(
            args.image_size, args.batch_size, args.steps, args.precision, args.threads
        )
        print(
            f"image_size={args.image_size} batch={args.batch_size} precision={resolve_precision(args.precision)} "
            f"threads={args.threads}"
        )
        print(f"byol_train_images_per_s={train_ips:.1f}")
        print(f"embed_images_per_s={embed_ips:.0f}")
    if args.bench == "train-step":

        def measure() -> float:
            return bench_train_step(args.shape, args.batch_size, args.steps, threads=args.threads)

        alone, beside = (
            alone_and_beside_busy(measure, args.competitors) if args.beside_busy else (measure(), None)
        )
        sps = alone
        print(f"shape={args.shape} batch={args.batch_size} threads={args.threads} "
              f"OMP_WAIT_POLICY={os.environ.get('OMP_WAIT_POLICY', '')} "
              f"GOMP_SPINCOUNT={os.environ.get('GOMP_SPINCOUNT', '')}")  # fmt: skip
        print(f"samples_per_s={sps:.0f}")
        if beside is not None:
            print(f"competitors={args.competitors}")
            print(f"beside_busy_samples_per_s={beside:.0f}")
            print(f"slowdown_beside_busy={alone / beside:.2f}")
        print(
            "the authors' model, timed beside this one: benchmarks/authors_cbet.py --authors-repo <checkout>"
        )
        if args.profile:
            print(profile_train_step(args.shape, args.batch_size, threads=args.threads))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
