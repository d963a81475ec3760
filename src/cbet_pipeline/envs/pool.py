"""A pool of simulator environments stepped in lockstep from whole arrays.

The envs are cut into `workers` contiguous slices (`np.array_split`); each slice lives in
one worker process ("spawn": every worker opens its own EGL context for rendering) that
steps *all* its envs per command. Commands and replies are whole NumPy arrays over a Pipe,
never per-env messages. With workers=1 the slice lives in this process: no subprocess,
easy to debug. Only workers with a running env get a step command: in the long tail of a
run most of them are idle, and waking them would only cost context switches.

The worker processes outlive a set of envs: `load` puts the next set into them, so the goal
sets of one evaluation share one start-up of the workers (each imports the simulator, a few
seconds) instead of paying it per set.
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
        cameras: tuple[str, ...] = (), options: dict[str, Any] | None = None,
    ):  # fmt: skip
        self.specs = list(specs)
        self.cameras = tuple(cameras)  # rendered for the policy at every step (visual policies)
        self.envs: list[SimulatorEnv] = []
        self.videos: dict[int, GoalVideo] = {}  # local slot -> video
        try:
            for j, spec in enumerate(self.specs):
                env = simulator.make_env(camera_size, self.cameras, max_steps, **(options or {}))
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


class _SliceHolder:
    """A worker's current slice: `load` closes the last one and builds the next from the same
    simulator; `close` finishes its videos and frees its envs."""

    def __init__(self, simulator: Simulator):
        self.simulator = simulator
        self.slice: EnvSlice | None = None

    def handle(self, command: str, payload: Any) -> Any:
        if command == "load":
            self.release()
            self.slice = EnvSlice(self.simulator, *payload)
            return None
        assert self.slice is not None, f"{command} before load"
        if command == "reset":
            return self.slice.reset()
        if command == "step":
            return self.slice.step(*payload)
        if command == "close":
            paths, self.slice = self.slice.close(), None
            return paths
        raise ValueError(f"unknown worker command {command!r}")

    def release(self) -> None:
        if self.slice is not None:
            self.slice.close()
            self.slice = None


def _worker_main(conn: Connection, simulator: Simulator) -> None:
    """Subprocess loop: answer commands (load, reset, step, close) until "exit" or a broken pipe."""
    die_with_parent()
    holder = _SliceHolder(simulator)
    try:
        conn.send(("ok", None))
        while True:
            command, payload = conn.recv()
            if command == "exit":
                break
            conn.send(("ok", holder.handle(command, payload)))
    except (EOFError, KeyboardInterrupt):
        pass  # the main process went away or was interrupted: just clean up
    except BaseException:
        try:
            conn.send(("error", traceback.format_exc()))
        except (BrokenPipeError, OSError):
            pass
    finally:
        holder.release()
        conn.close()


class _LocalWorker:
    """workers=1: the slice in this process, behind the same send/recv interface."""

    def __init__(self, simulator: Simulator):
        self._holder = _SliceHolder(simulator)
        self._reply: Any = None

    def wait_ready(self) -> None:
        pass

    def send(self, command: str, payload: Any = None) -> None:
        self._reply = self._holder.handle(command, payload)

    def recv(self) -> Any:
        reply, self._reply = self._reply, None
        return reply

    def shutdown(self) -> None:
        self._holder.release()


class _ProcessWorker:
    """A spawned process owning one slice; talks over a Pipe."""

    def __init__(self, ctx: Any, rank: int, simulator: Simulator):
        self.rank = rank
        self._conn, child = ctx.Pipe()
        self._proc = ctx.Process(target=_worker_main, args=(child, simulator), name=f"rollout-worker-{rank}",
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
                self._conn.send(("exit", None))  # the worker frees its envs (and videos) on the way out
            except (BrokenPipeError, OSError):
                pass
            self._proc.join(timeout)
        if self._proc.is_alive():
            log.warning("rollout worker %d did not stop; terminating it", self.rank)
            self._proc.terminate()
            self._proc.join(timeout)
        self._conn.close()


class EnvPool:
    """`workers` processes holding envs of `simulator`; use as a context manager.

    `load(specs, ...)` puts `len(specs)` envs into them, one contiguous slice per worker (at
    most one worker per env); `reset()` and `step(obs, actions, active)` take and return
    arrays over those envs in spec order; `close()` finishes their videos, frees them and
    returns the video paths. The processes stay for the next `load` until `shutdown`."""

    def __init__(self, simulator: Simulator, workers: int = 1):
        if workers < 1:
            raise ValueError(f"an env pool needs workers >= 1, got {workers}")
        self.simulator = simulator
        self.num_envs = 0
        self.cameras: tuple[str, ...] = ()
        self.slices: list[np.ndarray] = []
        self._workers: list[_LocalWorker | _ProcessWorker] = []
        self._handles: list[_LocalWorker | _ProcessWorker] = []  # the workers of the loaded envs
        try:
            if workers == 1:
                self._workers.append(_LocalWorker(simulator))
            else:
                ctx = mp.get_context("spawn")
                self._workers = [_ProcessWorker(ctx, rank, simulator) for rank in range(workers)]
            for w in self._workers:
                w.wait_ready()
        except BaseException:
            self.shutdown()
            raise
        self._frames: np.ndarray | None = None

    def load(
        self, specs: list[EnvSpec], camera_size: int, max_steps: int, cameras: tuple[str, ...] = (),
        options: dict[str, Any] | None = None,
    ) -> None:  # fmt: skip
        """Build `specs`' envs in the workers, in place of the last set (close it first to keep its
        videos); `options` go to the simulator's `make_env` (its declared `env_options`)."""
        self.simulator.check_env_options(options or {})
        n = len(specs)
        if n == 0:
            raise ValueError("an env pool needs envs, got none")
        if not self._workers:
            raise RuntimeError("the env pool is shut down")
        self.num_envs = n
        self.cameras = tuple(cameras)
        # contiguous: replies concatenate in order
        self.slices = np.array_split(np.arange(n), min(len(self._workers), n))
        self._handles = self._workers[: len(self.slices)]
        for h, idx in zip(self._handles, self.slices, strict=True):
            h.send(
                "load", ([specs[i] for i in idx], camera_size, max_steps, self.cameras, dict(options or {}))
            )
        for h in self._handles:
            h.recv()
        self._frames = None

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
        paths = [p for paths in self._broadcast("close") for p in paths]
        self._handles = []
        return paths

    def shutdown(self) -> None:
        for w in self._workers:
            w.shutdown()
        self._workers, self._handles = [], []

    def __enter__(self) -> EnvPool:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.shutdown()
