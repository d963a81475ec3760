"""Goal-conditioned rollouts: a pool of the dataset's envs in lockstep, one batched policy call per step.

Layout of the work
    N = goals x rollouts_per_goal envs; env i plays goal `i // rollouts_per_goal` and is reset
    with that goal episode's env seed, so its layout is the one the goal was recorded in.
    The envs live in an `envs.pool.EnvPool` (worker processes stepping whole slices); the
    policy runs in this process. Outcomes, scores and modes come from the dataset description.

Per step
    The policy always receives all N observations (finished envs repeat their final one),
    so slot i of the policy's history is env i for the whole run. Actions for finished envs
    are ignored (zeroed, and those envs are not stepped).

An env finishes when it terminates (block push: both blocks in distinct targets) or after `max_steps`;
with `stop_at_goal`, also once it has done everything its goal asks (for outcomes that stay
reached once reached, the kitchen's tasks: the rest of the run could not change its score).
"""

from __future__ import annotations

import contextlib
import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol, runtime_checkable

import numpy as np

from cbet_pipeline.envs.pool import EnvPool, EnvSpec
from cbet_pipeline.envs.task import DatasetDescription
from cbet_pipeline.evaluation.goals import GoalSet
from cbet_pipeline.progress import progress as progress_bar
from cbet_pipeline.recording.video import VideoWriter

if TYPE_CHECKING:
    import pandas as pd

log = logging.getLogger(__name__)


@runtime_checkable
class RolloutPolicy(Protocol):
    """Everything `run_rollouts` and `evaluate_goal_conditioned` use of a policy (`Policy` and
    `VisualPolicy` both are one)."""

    @property
    def goal_length(self) -> int:
        """G, the frames of a goal."""
        ...

    @property
    def conditioning(self) -> str:
        """ "goal" (goal frames), "label" (one-hot labels of the goal's mode) or "none" (BeT)."""
        ...

    @property
    def label_dim(self) -> int:
        """The labels' size when conditioning is "label"."""
        ...

    @property
    def cameras(self) -> tuple[str, ...]:
        """The cameras rendered for it at every step; () for a state-based policy."""
        ...

    def seed(self, seed: int) -> None:
        """Reseed the action sampling, so rollouts repeat exactly from the evaluation seed."""
        ...

    def reset(self, num_envs: int = 1) -> None:
        """Clear the observation history of each of `num_envs` env slots."""
        ...

    def act_batch(self, observations: np.ndarray, goals: np.ndarray | None = None, labels: np.ndarray | None = None,
                  images: dict[str, np.ndarray] | None = None, active: np.ndarray | None = None) -> np.ndarray:  # fmt: skip
        """observations [N, D], goals [N, G, D] or None, labels [N, L] or None, images
        {camera: uint8 [N, H, W, 3]} when it has cameras -> actions [N, A]. `active` [N] bool:
        the envs still running; the others' actions are not used, and may be left uncomputed."""
        ...


# ------------------------------------------------------------------------- results
PROBE_MOTION_SPAN = 50  # steps at each end of a rollout over which `probe_motion` averages


@dataclass
class RolloutResult:
    """Per-rollout outcomes as parallel arrays over N rollouts (row i is env i).

    An outcome is what the dataset description's `outcomes` says a state achieved (block
    push: the target each block sits in, or -1); `outcome_names` name its columns."""

    goal_index: np.ndarray  # [N] row of the goal in the GoalSet
    goal_mode: np.ndarray  # [N] mode of the goal episode ("conditioned mode"), -1 without modes
    goal_outcome: np.ndarray  # [N, A]
    outcome: np.ndarray  # [N, A] the final state's outcome
    score: np.ndarray  # [N] goal score, 0..max_score
    steps: np.ndarray  # [N] env steps taken
    achieved_mode: np.ndarray  # [N] the description's mode of the trajectory, or -1
    wall_s: float  # stepping loop wall time (policy + envs), setup excluded
    outcome_names: tuple[str, ...] = ()
    max_score: float = 1.0
    split: str = ""
    conditioned: bool = True
    rollout_index: np.ndarray | None = None  # [N] 0..R-1 within a goal
    goal_episode_index: np.ndarray | None = None  # [N]
    seed: np.ndarray | None = None  # [N] env seed used for reset
    initial_obs: np.ndarray | None = None  # [N, D]
    final_obs: np.ndarray | None = None  # [N, D]
    trace: np.ndarray | None = None  # [N, T+1, P] the description's probe dims; frozen after the end
    first_reached: np.ndarray | None = None  # [N, A] step at which each outcome column was reached
    goal_first_reached: np.ndarray | None = None  # [N, A] the same in the goal episode
    policy_s: float = float("nan")  # part of wall_s spent in act_batch
    setup_s: float = float("nan")  # worker start and env creation
    video_paths: list[Path] = field(default_factory=list)

    def __post_init__(self) -> None:
        for name in ("goal_index", "goal_mode", "steps", "achieved_mode"):
            setattr(self, name, np.asarray(getattr(self, name), dtype=np.int64).reshape(-1))
        n = len(self.goal_index)
        self.goal_outcome = np.asarray(self.goal_outcome, dtype=np.int64).reshape(n, -1)
        self.outcome = np.asarray(self.outcome, dtype=np.int64).reshape(n, -1)
        self.score = np.asarray(self.score, dtype=np.float64).reshape(-1)
        self.outcome_names = tuple(self.outcome_names) or tuple(
            f"outcome{a}" for a in range(self.outcome.shape[1])
        )
        sizes = {len(self.goal_mode), len(self.goal_outcome), len(self.outcome), len(self.score),
                 len(self.steps), len(self.achieved_mode)}  # fmt: skip
        if sizes != {n}:
            raise ValueError(f"rollout result fields disagree on the number of rollouts: {sizes | {n}}")
        if self.goal_outcome.shape != self.outcome.shape or self.outcome.shape[1] != len(self.outcome_names):
            raise ValueError(f"outcomes {self.outcome.shape} / goal outcomes {self.goal_outcome.shape} do not match "
                             f"the names {self.outcome_names}")  # fmt: skip

    @property
    def num_rollouts(self) -> int:
        return len(self.goal_index)

    @property
    def success(self) -> np.ndarray:
        """[N] bool: the goal was achieved in full."""
        return self.score >= self.max_score

    @property
    def normalized_score(self) -> np.ndarray:
        """[N] score over its maximum, 0..1: block push and kitchen on one scale."""
        return self.score / self.max_score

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

        columns: dict[str, Any] = {
            "rollout": np.arange(n),
            "goal_index": self.goal_index,
            "rollout_index": opt(self.rollout_index),
            "goal_episode_index": opt(self.goal_episode_index),
            "seed": opt(self.seed),
            "goal_mode": self.goal_mode,
            "achieved_mode": self.achieved_mode,
        }
        columns.update({f"goal_{name}": self.goal_outcome[:, a] for a, name in enumerate(self.outcome_names)})
        columns.update({name: self.outcome[:, a] for a, name in enumerate(self.outcome_names)})
        columns.update({"score": self.score, "steps": self.steps})
        # how fast the probes moved early and late (the fork's: the car's speed, m per step)
        if self.trace is not None:
            columns.update(zip(("probe_motion_start", "probe_motion_end"), self.probe_motion()))
        return pd.DataFrame(columns)

    def probe_motion(self, span: int = PROBE_MOTION_SPAN) -> tuple[np.ndarray, np.ndarray]:
        """[N] mean distance the probe dims moved per step over a rollout's first `span` steps,
        and over its last `span`: a policy that slows down over its drive shows it here."""
        moved = np.linalg.norm(np.diff(self.trace, axis=1), axis=2)  # [N, T]
        start, end = np.empty(len(moved)), np.empty(len(moved))
        for i, n in enumerate(self.steps):
            start[i] = moved[i, : min(span, n)].mean() if n else np.nan
            end[i] = moved[i, max(n - span, 0) : n].mean() if n else np.nan
        return start, end


# ------------------------------------------------------------------------- driver
def filmed_rollouts(n: int, count: int) -> np.ndarray:
    """Which of `n` rollouts to film: `count` spread evenly. The pool cuts its envs into
    contiguous slices, one per worker, and rendering a frame costs far more than a physics step
    (kitchen: about 32 ms against 2.2 ms), so filmed envs side by side would hold one worker
    back at every lockstep while the others wait."""
    count = int(np.clip(count, 0, n))
    return ((2 * np.arange(count) + 1) * n) // (2 * max(count, 1))  # the middle of each of count equal parts


def side_by_side(frames: np.ndarray) -> np.ndarray:
    """[N, C, H, W, 3] frames of C cameras -> [N, H, C x W, 3], the cameras left to right."""
    n, c, h, w, _ = frames.shape
    return frames.transpose(0, 2, 1, 3, 4).reshape(n, h, c * w, 3)


def write_outcome_videos(result: RolloutResult, task: DatasetDescription, kinds: list[str] | None,
                         frame_store: str | Path, video_dir: str | Path) -> list[Path]:  # fmt: skip
    """MP4s of one success (the goal's full score) and one failure per goal kind, from the
    frames the policy saw (`run_rollouts(frame_store=...)`): what it did right and wrong on
    each task, filmed only once the outcomes are known. `kinds` [goals]: each goal's kind
    (None: one kind for all). Named `<kind>_<success|failure>_rollout_<i>.mp4`."""
    frames = np.load(frame_store, mmap_mode="r")
    if len(frames) != result.num_rollouts:
        raise ValueError(
            f"{frame_store} holds {len(frames)} rollouts' frames, the result {result.num_rollouts}"
        )
    if frames.shape[2] % 2 or frames.shape[3] % 2:
        raise ValueError(f"frames of {frames.shape[2:4]} pixels: H.264 videos need even sizes")
    full = result.score >= task.goal_scores(result.goal_outcome, result.goal_outcome)
    fps = task.require_simulator().control_hz
    kind_of = np.array(
        ["all"] * result.num_rollouts if kinds is None else [kinds[g] for g in result.goal_index]
    )
    video_dir = Path(video_dir)
    video_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for kind in dict.fromkeys(kind_of.tolist()):
        for outcome, chosen in (("success", full), ("failure", ~full)):
            rows = np.flatnonzero((kind_of == kind) & chosen)
            if not len(rows):
                continue
            i = int(rows[0])
            path = video_dir / f"{kind}_{outcome}_rollout_{i:04d}.mp4"
            with VideoWriter(path, frames.shape[3], frames.shape[2], fps, codec="libx264", crf=18) as writer:
                for frame in frames[i, : int(result.steps[i]) + 1]:
                    writer.write(frame)
            paths.append(path)
    return paths


def run_rollouts(
    policy: RolloutPolicy,
    goal_set: GoalSet,
    task: DatasetDescription,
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
    pool: EnvPool | None = None,
    env_options: dict[str, Any] | None = None,
    stop_at_goal: bool = False,
    frame_store: str | Path | None = None,
) -> RolloutResult:
    """Roll `policy` out `rollouts_per_goal` times from each goal's layout in `task`'s simulator
    and score the outcomes with `task`'s rules.

    `conditioned=False` passes goals=None (the unconditional baseline); the outcomes are still
    scored against the goal whose layout each env started from. `record_video_for` rollouts,
    spread evenly over the run (`filmed_rollouts`), are filmed (the simulator's goal video)
    with the goal drawn in, into `video_dir`.

    A policy with a non-empty `cameras` attribute (a visual policy) gets this step's frames
    of those cameras as `act_batch(..., images={camera: [N, H, W, 3]})`, and its goals from
    `goal_observations` [len(goal_set), G, D] (the goal frames encoded), not the goal states.
    `goal_labels` [len(goal_set), L] are passed as `labels=` (a label-conditioned policy).
    `pool`: running workers of `task`'s simulator to build the envs in (several runs share
    their start-up); without one, `min(workers, rollouts)` workers are started for this run.
    `env_options`: a scene change the simulator's `make_env` takes (the kitchen's distractors).
    `stop_at_goal`: end an env's run at the step its goal's score is full (only for a dataset
    whose outcomes, once reached, stay reached: the score is the same, the steps are saved).
    `frame_store`: a visual policy's camera frames of every step, the cameras side by side, kept
    in this `.npy` file [N, max_steps + 1, H, cameras x W, 3] (`write_outcome_videos` films
    chosen rollouts from it after the run, when their outcomes are known).
    """
    simulator = task.require_simulator()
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
    if stop_at_goal and not task.outcome_once_reached:
        raise ValueError(f"stop_at_goal needs outcomes that stay reached; {task.name}'s are read at the end")
    n = len(goal_set) * rollouts_per_goal
    record_video_for = int(np.clip(record_video_for, 0, n))
    if record_video_for and video_dir is None:
        raise ValueError("record_video_for > 0 needs a video_dir")
    if record_video_for and camera_size % 2:
        raise ValueError(f"camera_size must be even for H.264 videos, got {camera_size}")

    goal_index = np.repeat(np.arange(len(goal_set)), rollouts_per_goal)
    rollout_index = np.tile(np.arange(rollouts_per_goal), len(goal_set))
    env_seed = goal_set.seed[goal_index]
    cameras = tuple(policy.cameras)
    goal_source = goal_set.states if goal_observations is None else np.asarray(goal_observations, np.float32)
    if len(goal_source) != len(goal_set):
        raise ValueError(f"goal_observations has {len(goal_source)} goals, the goal set {len(goal_set)}")
    goals = goal_source[goal_index] if conditioned else None  # [N, G, D]
    labels = (
        None if goal_labels is None or not conditioned else np.asarray(goal_labels, np.float32)[goal_index]
    )
    specs = []
    filmed = set(filmed_rollouts(n, record_video_for).tolist())
    for i in range(n):
        g = int(goal_index[i])
        path = None
        if i in filmed:
            assert video_dir is not None
            name = f"rollout_{i:04d}_goal{g:03d}_{goal_set.episode_name[g]}.mp4"
            path = str(Path(video_dir) / name)
        specs.append(EnvSpec(i, int(env_seed[i]), path, goal_set.final_state[g] if path else None))

    start = time.perf_counter()
    with contextlib.ExitStack() as own:
        if pool is None:
            pool = own.enter_context(EnvPool(simulator, min(workers, n)))
        elif pool.simulator is not simulator:
            raise ValueError(f"the env pool runs another simulator than {task.name}'s")
        pool.load(specs, camera_size, max_steps, cameras, env_options)
        obs, frames = pool.reset()
        setup_s = time.perf_counter() - start
        store = None
        if frame_store is not None and frames is not None:
            store = np.lib.format.open_memmap(frame_store, mode="w+", dtype=np.uint8,
                                              shape=(n, max_steps + 1, *side_by_side(frames).shape[1:]))  # fmt: skip
            store[:, 0] = side_by_side(frames)

        def act(obs: np.ndarray) -> np.ndarray:
            images = {camera: frames[:, c] for c, camera in enumerate(cameras)} if cameras else None
            return policy.act_batch(obs, goals, labels=labels, images=images, active=active)

        policy.seed(seed)
        policy.reset(num_envs=n)
        trajectory = np.empty((n, max_steps + 1, obs.shape[1]), dtype=np.float32)
        trajectory[:, 0] = obs
        active = np.ones(n, dtype=bool)
        steps = np.zeros(n, dtype=np.int64)
        goal_outcome = goal_set.outcome[goal_index]
        if stop_at_goal:
            full_score = task.goal_scores(goal_outcome, goal_outcome)
            reached = np.asarray(task.outcomes(obs), dtype=np.float64)  # the most each outcome has reached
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
            if actions.shape != (n, task.action_dim):
                raise ValueError(f"act_batch returned shape {actions.shape}, expected {(n, task.action_dim)}")
            bad = active & ~np.isfinite(actions).all(axis=1)
            if bad.any():
                raise ValueError(
                    f"non-finite actions at step {t} for rollouts {np.flatnonzero(bad)[:10].tolist()}"
                )
            actions = np.where(active[:, None], actions, 0.0).astype(np.float32)
            obs, terminated, frames = pool.step(obs, actions, active)
            if store is not None:
                store[:, t + 1] = side_by_side(frames)
            steps += active
            trajectory[:, t + 1] = obs
            active &= ~terminated
            if stop_at_goal:
                reached = np.maximum(reached, task.outcomes(obs))
                active &= ~((full_score > 0) & (task.goal_scores(reached, goal_outcome) >= full_score))
            t_run = t + 1
            bar.update()
            bar.set_postfix(active=int(active.sum()), refresh=False)
        bar.close()
        if store is not None:
            store.flush()
            del store
        wall_s = time.perf_counter() - loop_start
        video_paths = [Path(p) for p in pool.close()]

    trajectory = trajectory[:, : t_run + 1]
    final_obs = trajectory[:, -1]
    outcome, first_reached = task.trajectory_outcomes(trajectory)
    result = RolloutResult(
        goal_index=goal_index,
        goal_mode=goal_set.mode[goal_index],
        goal_outcome=goal_outcome,
        outcome=outcome,
        score=task.goal_scores(outcome, goal_outcome),
        steps=steps,
        achieved_mode=task.modes_of(trajectory),
        wall_s=wall_s,
        outcome_names=task.outcome_names,
        max_score=task.max_score,
        split=goal_set.split,
        conditioned=conditioned,
        rollout_index=rollout_index,
        goal_episode_index=goal_set.episode_index[goal_index],
        seed=env_seed,
        initial_obs=trajectory[:, 0].copy(),
        final_obs=final_obs.copy(),
        trace=trajectory[:, :, list(task.probe_dims)].copy(),
        first_reached=first_reached,
        goal_first_reached=None if goal_set.first_reached is None else goal_set.first_reached[goal_index],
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
