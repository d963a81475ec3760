"""A pool of simulator environments stepped in lockstep from whole arrays.

The envs are cut into `workers` contiguous slices (`np.array_split`); each slice lives in
one worker process ("spawn": every worker opens its own EGL context for rendering) that
steps *all* its envs per command. Commands and replies are whole NumPy arrays over a Pipe,
never per-env messages. With workers=1 the slice lives in this process: no subprocess,
easy to debug. Only workers with a running env get a step command: in the long tail of a
run most of them are idle, and waking them would only cost context switches.
"""

from __future__ import annotations

import logging
import multiprocessing as mp
import traceback
from dataclasses import dataclass
from multiprocessing.connection import Connection
from typing import Any

import numpy as np

from cbet_pipeline.envs.task import GoalVideo, Simulator, SimulatorEnv
from cbet_pipeline.processes import die_with_parent

log = logging.getLogger(__name__)


class RolloutWorkerError(RuntimeError):
    """A worker process failed; the message carries its traceback."""


@dataclass(frozen=True)
class EnvSpec:
    """One env of a slice: its global index, reset seed and optional goal video."""

    index: int
    seed: int
    video_path: str | None = None
    goal_state: np.ndarray | None = None  # drawn into the video


class EnvSlice:
    """The envs one worker owns, reset and stepped together from whole arrays."""

    def __init__(
        self, simulator: Simulator, specs: list[EnvSpec], camera_size: int, max_steps: int,
        cameras: tuple[str, ...] = (),
    ):  # fmt: skip
        self.specs = list(specs)
        self.cameras = tuple(cameras)  # rendered for the policy at every step (visual policies)
        self.envs: list[SimulatorEnv] = []
        self.videos: dict[int, GoalVideo] = {}  # local slot -> video
        try:
            for j, spec in enumerate(self.specs):
                env = simulator.make_env(camera_size, self.cameras, max_steps)
                self.envs.append(env)
                if spec.video_path is not None:
                    self.videos[j] = simulator.goal_video(
                        env, spec.video_path, spec.goal_state, camera_size, simulator.control_hz
                    )
        except BaseException:
            self.close()
            raise
        self._obs: np.ndarray | None = None
        self._images = np.zeros(
            (len(self.envs), len(self.cameras), camera_size, camera_size, 3), dtype=np.uint8
        )

    def reset(self) -> tuple[np.ndarray, np.ndarray | None]:
        """([n, D] initial observations, [n, C, H, W, 3] frames or None); seeds from the specs."""
        first = [env.reset(seed=spec.seed)[0] for env, spec in zip(self.envs, self.specs, strict=True)]
        self._obs = np.stack(first).astype(np.float32)
        self._capture(range(len(self.envs)))
        return self._obs.copy(), self._frames(range(len(self.envs)))

    def step(
        self, actions: np.ndarray, active: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """Step the `active` envs; returns ([n, D] obs, [n] terminated, frames or None).
        Inactive envs keep their last obs and frames."""
        assert self._obs is not None, "reset before step"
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
            video = self.videos.get(int(j))
            if video is not None:
                video.capture(self.envs[j])

    def close(self) -> list[str]:
        """Finish videos and free every env's GL context; returns the video paths written."""
        paths = [str(v.close()) for v in self.videos.values()]
        self.videos = {}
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


def _worker_main(conn: Connection, *slice_args: Any) -> None:
    """Subprocess loop: build the slice, then answer commands until "close" or a broken pipe."""
    die_with_parent()
    env_slice: EnvSlice | None = None
    try:
        env_slice = EnvSlice(*slice_args)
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

    def __init__(self, *slice_args: Any):
        self._slice: EnvSlice | None = EnvSlice(*slice_args)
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

    def __init__(self, ctx: Any, rank: int, *slice_args: Any):
        self.rank = rank
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(target=_worker_main, args=(child, *slice_args), name=f"rollout-worker-{rank}",
                                 daemon=True)  # fmt: skip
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


class EnvPool:
    """`len(specs)` envs of `simulator` over `workers` slices; use as a context manager.

    `reset()` and `step(actions, active)` take and return arrays over all envs in spec order;
    `close()` finishes the videos and returns their paths."""

    def __init__(
        self, simulator: Simulator, specs: list[EnvSpec], camera_size: int, max_steps: int,
        cameras: tuple[str, ...] = (), workers: int = 1,
    ):  # fmt: skip
        n = len(specs)
        if n == 0 or workers < 1:
            raise ValueError(f"an env pool needs envs and workers >= 1, got {n} envs, {workers} workers")
        self.num_envs = n
        self.cameras = tuple(cameras)
        # contiguous: replies concatenate in order
        self.slices = np.array_split(np.arange(n), min(workers, n))
        self._handles: list[_LocalWorker | _ProcessWorker] = []
        try:
            if len(self.slices) == 1:
                self._handles.append(_LocalWorker(simulator, specs, camera_size, max_steps, self.cameras))
            else:
                ctx = mp.get_context("spawn")
                for rank, idx in enumerate(self.slices):
                    self._handles.append(_ProcessWorker(ctx, rank, simulator, [specs[i] for i in idx], camera_size,
                                                        max_steps, self.cameras))  # fmt: skip
            for h in self._handles:
                h.wait_ready()
        except BaseException:
            self.shutdown()
            raise
        self._frames: np.ndarray | None = None

    def _broadcast(self, command: str) -> list[Any]:
        for h in self._handles:
            h.send(command)
        return [h.recv() for h in self._handles]

    def reset(self) -> tuple[np.ndarray, np.ndarray | None]:
        replies = self._broadcast("reset")
        self._frames = np.concatenate([r[1] for r in replies]) if self.cameras else None
        return np.concatenate([r[0] for r in replies]), self._frames

    def step(self, obs: np.ndarray, actions: np.ndarray, active: np.ndarray):
        """Step the active envs: (new obs, terminated, frames); others keep `obs` and frames."""
        obs = obs.copy()  # the caller may keep the previous array (a policy's history)
        terminated = np.zeros(self.num_envs, dtype=bool)
        busy = [k for k, idx in enumerate(self.slices) if active[idx].any()]
        for k in busy:
            self._handles[k].send("step", (actions[self.slices[k]], active[self.slices[k]]))
        for k in busy:
            obs[self.slices[k]], terminated[self.slices[k]], slice_frames = self._handles[k].recv()
            if self._frames is not None:
                self._frames[self.slices[k]] = slice_frames
        return obs, terminated, self._frames

    def close(self) -> list[str]:
        return [p for paths in self._broadcast("close") for p in paths]

    def shutdown(self) -> None:
        for h in self._handles:
            h.shutdown()
        self._handles = []

    def __enter__(self) -> EnvPool:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.shutdown()
