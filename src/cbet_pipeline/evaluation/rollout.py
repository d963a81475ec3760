"""Goal-conditioned rollouts: many block-push envs in lockstep, one batched policy call per step.

Layout of the work
    N = goals x rollouts_per_goal envs; env i plays goal `i // rollouts_per_goal` and is reset
    with that goal episode's env seed, so its layout is the one the goal was recorded in.
    The envs are cut into `workers` contiguous slices (`np.array_split`); each slice lives in
    one worker process ("spawn": every worker opens its own EGL context for videos) that
    steps *all* its envs per command. Commands and replies are whole NumPy arrays over a
    Pipe, never per-env messages. The policy runs in the main process.
    With workers=1 the slice lives in the main process: no subprocess, easy to debug.

Per step
    The policy always receives all N observations (finished envs repeat their final one),
    so slot i of the policy's history is env i for the whole run. Actions for finished envs
    are ignored (zeroed, and those envs are not stepped).

An env finishes when it terminates (both blocks in distinct targets) or after `max_steps`.
"""

from __future__ import annotations

import dataclasses
import logging
import multiprocessing as mp
import time
import traceback
from dataclasses import dataclass, field
from multiprocessing.connection import Connection
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

from cbet_pipeline.envs.blockpush.env import (
    OBS_BLOCKS_XY,
    OBS_DIM,
    BlockPushConfig,
    BlockPushMultimodalEnv,
    blocks_in_targets,
    goal_score,
)
from cbet_pipeline.evaluation.goals import GoalSet, achieved_modes
from cbet_pipeline.evaluation.render import GoalVideoRecorder
from cbet_pipeline.processes import die_with_parent
from cbet_pipeline.progress import progress as progress_bar

if TYPE_CHECKING:
    import pandas as pd

log = logging.getLogger(__name__)


@runtime_checkable
class PolicyProtocol(Protocol):
    """What `run_rollouts` needs from a policy.

    Optional: a `seed(seed: int) -> None` method; when present `run_rollouts` calls it before
    `reset`, so a sampling policy's rollouts are reproducible from the evaluation seed.
    A visual policy also has `cameras` (names) and takes `images={camera: [N, H, W, 3]}`; a
    label-conditioned one takes `labels=[N, L]`.
    """

    goal_length: int  # G, frames in a goal

    def reset(self, num_envs: int = 1) -> None:
        """Clear the observation history of each of `num_envs` env slots."""
        ...

    def act_batch(self, observations: np.ndarray, goals: np.ndarray | None) -> np.ndarray:
        """observations [N, 16] float32, goals [N, G, 16] float32 or None -> actions [N, 2]."""
        ...


class RolloutWorkerError(RuntimeError):
    """A worker process failed; the message carries its traceback."""


# ------------------------------------------------------------------------- results
@dataclass
class RolloutResult:
    """Per-rollout outcomes as parallel arrays over N rollouts (row i is env i)."""

    goal_index: np.ndarray  # [N] row of the goal in the GoalSet
    goal_mode: np.ndarray  # [N] mode of the goal episode ("conditioned mode")
    goal_block_target: np.ndarray  # [N, 2]
    block_target: np.ndarray  # [N, 2] final target of each block, -1 if none
    score: np.ndarray  # [N] goal score 0 / 0.5 / 1
    steps: np.ndarray  # [N] env steps taken
    achieved_mode: np.ndarray  # [N] see goals.achieved_modes; -1 if not both in distinct targets
    wall_s: float  # stepping loop wall time (policy + envs), setup excluded
    split: str = ""
    conditioned: bool = True
    rollout_index: np.ndarray | None = None  # [N] 0..R-1 within a goal
    goal_episode_index: np.ndarray | None = None  # [N]
    seed: np.ndarray | None = None  # [N] env seed used for reset
    initial_obs: np.ndarray | None = None  # [N, 16]
    final_obs: np.ndarray | None = None  # [N, 16]
    block_xy: np.ndarray | None = None  # [N, T+1, 4] block0 xy, block1 xy; frozen after the end
    policy_s: float = float("nan")  # part of wall_s spent in act_batch
    setup_s: float = float("nan")  # worker start and env creation
    video_paths: list[Path] = field(default_factory=list)

    def __post_init__(self) -> None:
        for name in ("goal_index", "goal_mode", "steps", "achieved_mode"):
            setattr(self, name, np.asarray(getattr(self, name), dtype=np.int64).reshape(-1))
        self.goal_block_target = np.asarray(self.goal_block_target, dtype=np.int64).reshape(-1, 2)
        self.block_target = np.asarray(self.block_target, dtype=np.int64).reshape(-1, 2)
        self.score = np.asarray(self.score, dtype=np.float64).reshape(-1)
        n = len(self.goal_index)
        sizes = {len(self.goal_mode), len(self.goal_block_target), len(self.block_target), len(self.score),
                 len(self.steps), len(self.achieved_mode)}  # fmt: skip
        if sizes != {n}:
            raise ValueError(f"rollout result fields disagree on the number of rollouts: {sizes | {n}}")

    @property
    def num_rollouts(self) -> int:
        return len(self.goal_index)

    @property
    def success(self) -> np.ndarray:
        """[N] bool: the goal's assignment was achieved in full."""
        return self.score >= 1.0

    @property
    def total_env_steps(self) -> int:
        return int(self.steps.sum())

    @property
    def env_steps_per_s(self) -> float:
        return self.total_env_steps / self.wall_s if self.wall_s > 0 else float("nan")

    def to_frame(self) -> pd.DataFrame:
        """One row per rollout, for a CSV or Parquet that ties each number to its goal episode."""
        import pandas as pd  # only callers who want a table pay for pandas

        n = self.num_rollouts

        def opt(a: np.ndarray | None) -> np.ndarray:
            return np.full(n, -1, dtype=np.int64) if a is None else np.asarray(a)

        return pd.DataFrame(
            {
                "rollout": np.arange(n),
                "goal_index": self.goal_index,
                "rollout_index": opt(self.rollout_index),
                "goal_episode_index": opt(self.goal_episode_index),
                "seed": opt(self.seed),
                "goal_mode": self.goal_mode,
                "achieved_mode": self.achieved_mode,
                "goal_block0_target": self.goal_block_target[:, 0],
                "goal_block1_target": self.goal_block_target[:, 1],
                "block0_target": self.block_target[:, 0],
                "block1_target": self.block_target[:, 1],
                "score": self.score,
                "steps": self.steps,
            }
        )


# ------------------------------------------------------------------------- workers
@dataclass(frozen=True)
class EnvSpec:
    """One env of a slice: its global rollout index, reset seed and optional video."""

    index: int
    seed: int
    video_path: str | None = None
    goal_state: np.ndarray | None = None  # [16] drawn into the video


class EnvSlice:
    """The envs one worker owns, reset and stepped together from whole arrays."""

    def __init__(self, specs: list[EnvSpec], camera_size: int, max_steps: int, cameras: tuple[str, ...] = ()):
        config = dataclasses.replace(BlockPushConfig(), max_episode_steps=max_steps)
        self.specs = list(specs)
        self.cameras = tuple(cameras)  # rendered for the policy at every step (visual policies)
        self.envs: list[BlockPushMultimodalEnv] = []
        self.recorders: dict[int, GoalVideoRecorder] = {}  # local slot -> recorder
        try:
            for j, spec in enumerate(self.specs):
                env = BlockPushMultimodalEnv(
                    camera_size=camera_size, cameras=self.cameras or ("overhead",), config=config
                )
                self.envs.append(env)
                if spec.video_path is not None:
                    self.recorders[j] = GoalVideoRecorder(
                        env.model, spec.video_path, spec.goal_state, camera_size, config.control_hz
                    )
        except BaseException:
            self.close()
            raise
        self._obs = np.zeros((len(self.envs), OBS_DIM), dtype=np.float32)
        self._images = np.zeros(
            (len(self.envs), len(self.cameras), camera_size, camera_size, 3), dtype=np.uint8
        )

    def reset(self) -> tuple[np.ndarray, np.ndarray | None]:
        """([n, 16] initial observations, [n, C, H, W, 3] frames or None); seeds from the specs."""
        for j, (env, spec) in enumerate(zip(self.envs, self.specs, strict=True)):
            self._obs[j], _ = env.reset(seed=spec.seed)
        self._capture(range(len(self.envs)))
        return self._obs.copy(), self._frames(range(len(self.envs)))

    def step(
        self, actions: np.ndarray, active: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """Step the `active` envs; returns ([n, 16] obs, [n] terminated, frames or None).
        Inactive envs keep their last obs and frames."""
        terminated = np.zeros(len(self.envs), dtype=bool)
        live = np.flatnonzero(active)
        for j in live:
            self._obs[j], _, terminated[j], _, _ = self.envs[j].step(actions[j])
        self._capture(live)
        return self._obs.copy(), terminated, self._frames(live)

    def _frames(self, slots) -> np.ndarray | None:
        if not self.cameras:
            return None
        for j in slots:
            for c, camera in enumerate(self.cameras):
                self._images[j, c] = self.envs[j].render_camera(camera)
        return self._images.copy()

    def _capture(self, slots) -> None:
        for j in slots:
            recorder = self.recorders.get(int(j))
            if recorder is not None:
                recorder.capture(self.envs[j].data)

    def close(self) -> list[str]:
        """Finish videos and free every env's GL context; returns the video paths written."""
        paths = [str(r.close()) for r in self.recorders.values()]
        self.recorders = {}
        for env in self.envs:
            env.close()
        self.envs = []
        return paths


def _dispatch(env_slice: EnvSlice, command: str, payload: Any) -> Any:
    if command == "reset":
        return env_slice.reset()
    if command == "step":
        return env_slice.step(*payload)
    if command == "close":
        return env_slice.close()
    raise ValueError(f"unknown worker command {command!r}")


def _worker_main(
    conn: Connection, specs: list[EnvSpec], camera_size: int, max_steps: int, cameras: tuple[str, ...] = ()
) -> None:
    """Subprocess loop: build the slice, then answer commands until "close" or a broken pipe."""
    die_with_parent()
    env_slice: EnvSlice | None = None
    try:
        env_slice = EnvSlice(specs, camera_size, max_steps, cameras)
        conn.send(("ok", None))
        while True:
            command, payload = conn.recv()
            result = _dispatch(env_slice, command, payload)
            conn.send(("ok", result))
            if command == "close":
                env_slice = None
                break
    except (EOFError, KeyboardInterrupt):
        pass  # the main process went away or was interrupted: just clean up
    except BaseException:
        try:
            conn.send(("error", traceback.format_exc()))
        except (BrokenPipeError, OSError):
            pass
    finally:
        if env_slice is not None:
            env_slice.close()
        conn.close()


class _LocalWorker:
    """workers=1: the slice in this process, behind the same send/recv interface."""

    def __init__(self, specs: list[EnvSpec], camera_size: int, max_steps: int, cameras: tuple[str, ...] = ()):
        self._slice: EnvSlice | None = EnvSlice(specs, camera_size, max_steps, cameras)
        self._reply: Any = None

    def wait_ready(self) -> None:
        pass

    def send(self, command: str, payload: Any = None) -> None:
        assert self._slice is not None
        self._reply = _dispatch(self._slice, command, payload)
        if command == "close":
            self._slice = None

    def recv(self) -> Any:
        reply, self._reply = self._reply, None
        return reply

    def shutdown(self) -> None:
        if self._slice is not None:
            self._slice.close()
            self._slice = None


class _ProcessWorker:
    """A spawned process owning one slice; talks over a Pipe."""

    def __init__(
        self,
        ctx: Any,
        rank: int,
        specs: list[EnvSpec],
        camera_size: int,
        max_steps: int,
        cameras: tuple[str, ...] = (),
    ):
        self.rank = rank
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(
            target=_worker_main, args=(child, specs, camera_size, max_steps, cameras), name=f"rollout-worker-{rank}",
            daemon=True,
        )  # fmt: skip
        self._proc.start()
        child.close()

    def wait_ready(self) -> None:
        self.recv()

    def send(self, command: str, payload: Any = None) -> None:
        try:
            self._conn.send((command, payload))
        except (BrokenPipeError, OSError) as err:
            raise RolloutWorkerError(f"rollout worker {self.rank} is gone ({err})") from err

    def recv(self) -> Any:
        try:
            status, value = self._conn.recv()
        except EOFError as err:
            raise RolloutWorkerError(
                f"rollout worker {self.rank} died (exit code {self._proc.exitcode})"
            ) from err
        if status == "error":
            raise RolloutWorkerError(f"rollout worker {self.rank} failed:\n{value}")
        return value

    def shutdown(self, timeout: float = 10.0) -> None:
        if self._proc.is_alive():
            try:
                self._conn.send(("close", None))
                if self._conn.poll(timeout):
                    self._conn.recv()
            except (BrokenPipeError, EOFError, OSError):
                pass
            self._proc.join(timeout)
        if self._proc.is_alive():
            log.warning("rollout worker %d did not stop; terminating it", self.rank)
            self._proc.terminate()
            self._proc.join(timeout)
        self._conn.close()


# ------------------------------------------------------------------------- driver
def run_rollouts(
    policy: PolicyProtocol,
    goal_set: GoalSet,
    rollouts_per_goal: int = 2,
    max_steps: int = 300,
    workers: int = 2,
    conditioned: bool = True,
    record_video_for: int = 0,
    camera_size: int = 96,
    seed: int = 0,
    video_dir: str | Path | None = None,
    progress: bool = True,
    goal_observations: np.ndarray | None = None,
    goal_labels: np.ndarray | None = None,
) -> RolloutResult:
    """Roll `policy` out `rollouts_per_goal` times from each goal's layout and score the outcomes.

    `conditioned=False` passes goals=None (the unconditional baseline); the outcomes are still
    scored against the goal whose layout each env started from. The first `record_video_for`
    rollouts are filmed from the overhead camera with the goal drawn in, into `video_dir`.

    A policy with a non-empty `cameras` attribute (a visual policy) gets this step's frames
    of those cameras as `act_batch(..., images={camera: [N, H, W, 3]})`, and its goals from
    `goal_observations` [len(goal_set), G, D] (the goal frames encoded), not the goal states.
    `goal_labels` [len(goal_set), L] are passed as `labels=` (a label-conditioned policy).
    """
    if len(goal_set) == 0:
        raise ValueError("goal set is empty")
    if rollouts_per_goal < 1 or max_steps < 1 or workers < 1:
        raise ValueError(
            f"rollouts_per_goal, max_steps and workers must be >= 1, got {rollouts_per_goal}, {max_steps}, {workers}"
        )
    if conditioned and int(policy.goal_length) != goal_set.goal_length:
        raise ValueError(
            f"policy expects goals of {policy.goal_length} frames, goal set has {goal_set.goal_length}"
        )
    n = len(goal_set) * rollouts_per_goal
    record_video_for = int(np.clip(record_video_for, 0, n))
    if record_video_for and video_dir is None:
        raise ValueError("record_video_for > 0 needs a video_dir")
    if record_video_for and camera_size % 2:
        raise ValueError(f"camera_size must be even for H.264 videos, got {camera_size}")

    goal_index = np.repeat(np.arange(len(goal_set)), rollouts_per_goal)
    rollout_index = np.tile(np.arange(rollouts_per_goal), len(goal_set))
    env_seed = goal_set.seed[goal_index]
    cameras = tuple(getattr(policy, "cameras", ()) or ())
    goal_source = goal_set.states if goal_observations is None else np.asarray(goal_observations, np.float32)
    if len(goal_source) != len(goal_set):
        raise ValueError(f"goal_observations has {len(goal_source)} goals, the goal set {len(goal_set)}")
    goals = goal_source[goal_index] if conditioned else None  # [N, G, D]
    labels = None if goal_labels is None or not conditioned else np.asarray(goal_labels, np.float32)[goal_index]
    specs = []
    for i in range(n):
        g = int(goal_index[i])
        path = None
        if i < record_video_for:
            assert video_dir is not None
            name = f"rollout_{i:04d}_goal{g:03d}_{goal_set.episode_name[g]}.mp4"
            path = str(Path(video_dir) / name)
        specs.append(EnvSpec(i, int(env_seed[i]), path, goal_set.final_state[g] if path else None))

    workers = min(workers, n)
    slices = np.array_split(np.arange(n), workers)  # contiguous: concatenated replies are in env order
    start = time.perf_counter()
    handles: list[_LocalWorker | _ProcessWorker] = []
    video_paths: list[Path] = []
    try:
        if workers == 1:
            handles.append(_LocalWorker(specs, camera_size, max_steps, cameras))
        else:
            ctx = mp.get_context("spawn")
            for rank, idx in enumerate(slices):
                handles.append(
                    _ProcessWorker(ctx, rank, [specs[i] for i in idx], camera_size, max_steps, cameras)
                )
        for h in handles:
            h.wait_ready()

        def broadcast(command: str) -> list[Any]:
            for h in handles:
                h.send(command)
            return [h.recv() for h in handles]

        replies = broadcast("reset")
        obs = np.concatenate([r[0] for r in replies])
        frames = np.concatenate([r[1] for r in replies]) if cameras else None  # [N, C, H, W, 3]
        setup_s = time.perf_counter() - start

        def act(obs: np.ndarray) -> np.ndarray:
            extra: dict[str, Any] = {}
            if labels is not None:
                extra["labels"] = labels
            if cameras:
                extra["images"] = {camera: frames[:, c] for c, camera in enumerate(cameras)}
            return policy.act_batch(obs, goals, **extra)

        if callable(getattr(policy, "seed", None)):
            policy.seed(seed)  # type: ignore[attr-defined]
        policy.reset(num_envs=n)
        trajectory = np.empty((n, max_steps + 1, OBS_DIM), dtype=np.float32)
        trajectory[:, 0] = obs
        active = np.ones(n, dtype=bool)
        steps = np.zeros(n, dtype=np.int64)
        policy_s, t_run = 0.0, 0
        loop_start = time.perf_counter()
        bar = progress_bar(
            total=max_steps, desc=f"rollouts x{n}", unit="step", disable=not progress, leave=False
        )
        for t in range(max_steps):
            if not active.any():
                break
            t_policy = time.perf_counter()
            actions = np.asarray(act(obs), dtype=np.float32)
            policy_s += time.perf_counter() - t_policy
            if actions.shape != (n, 2):
                raise ValueError(f"act_batch returned shape {actions.shape}, expected {(n, 2)}")
            bad = active & ~np.isfinite(actions).all(axis=1)
            if bad.any():
                raise ValueError(
                    f"non-finite actions at step {t} for rollouts {np.flatnonzero(bad)[:10].tolist()}"
                )
            actions = np.where(active[:, None], actions, 0.0).astype(np.float32)
            # Only workers with a running env get a command: in the long tail of a run most
            # of them are idle, and waking them would only cost context switches.
            busy = [k for k, idx in enumerate(slices) if active[idx].any()]
            for k in busy:
                handles[k].send("step", (actions[slices[k]], active[slices[k]]))
            obs = obs.copy()  # the policy may keep the previous array in its history
            terminated = np.zeros(n, dtype=bool)
            for k in busy:
                obs[slices[k]], terminated[slices[k]], slice_frames = handles[k].recv()
                if cameras:
                    frames[slices[k]] = slice_frames
            steps += active
            trajectory[:, t + 1] = obs
            active &= ~terminated
            t_run = t + 1
            bar.update()
            bar.set_postfix(active=int(active.sum()), refresh=False)
        bar.close()
        wall_s = time.perf_counter() - loop_start
        for paths in broadcast("close"):
            video_paths.extend(Path(p) for p in paths)
    finally:
        for h in handles:
            h.shutdown()

    trajectory = trajectory[:, : t_run + 1]
    final_obs = trajectory[:, -1]
    block_target = blocks_in_targets(final_obs)
    goal_bt = goal_set.block_target[goal_index]
    result = RolloutResult(
        goal_index=goal_index,
        goal_mode=goal_set.mode[goal_index],
        goal_block_target=goal_bt,
        block_target=block_target,
        score=goal_score(block_target, goal_bt),
        steps=steps,
        achieved_mode=achieved_modes(trajectory),
        wall_s=wall_s,
        split=goal_set.split,
        conditioned=conditioned,
        rollout_index=rollout_index,
        goal_episode_index=goal_set.episode_index[goal_index],
        seed=env_seed,
        initial_obs=trajectory[:, 0].copy(),
        final_obs=final_obs.copy(),
        block_xy=trajectory[:, :, OBS_BLOCKS_XY].copy(),
        policy_s=policy_s,
        setup_s=setup_s,
        video_paths=sorted(video_paths),
    )
    log.info(
        "%d %s rollouts (%s): goal score %.3f, %d env steps in %.1f s (%.0f steps/s, policy %.1f s)",
        n, goal_set.split, "conditioned" if conditioned else "unconditional", result.score.mean(),
        result.total_env_steps, wall_s, result.env_steps_per_s, policy_s,
    )  # fmt: skip
    return result
