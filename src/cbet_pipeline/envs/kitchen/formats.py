"""The field's kitchen data in the project's 89-D kitchen state (layout in `env.py`).

- BeT's relay-kitchen arrays: 60-D, the 30 joint positions the policy sees (robot 9 + objects
  21, the same as our `OBS_DIMS`) then a 30-D goal, which is dropped;
- Minari's FrankaKitchen-v1 `observation`: 59-D, robot qpos 9, robot qvel 9, object qpos 21,
  object qvel 20 (gymnasium-robotics' `_get_obs`).

Neither holds the noise-free joints: the true positions are filled with the observed ones, and
where the velocities are missing (BeT) they are estimated by finite differences. Only replay
reads those; the policy and the task checks read the positions.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from cbet_pipeline.envs.kitchen.collect import multi_hot
from cbet_pipeline.envs.kitchen.env import COMPLETION_THRESHOLD, NQ, NV, STATE_DIM, TASKS, task_completion
from cbet_pipeline.recording import RecordingError

RELAY_DIMS = (60, 30)  # BeT's arrays carry a 30-D goal after the state; some copies drop it
MINARI_DIM = 59
KETTLE_QUAT = slice(26, 30)  # of the 30 joint positions: the kettle's orientation, w x y z


def _quaternion_rates(quats: np.ndarray, dt: float) -> np.ndarray:
    """[T, 3] body angular velocity between successive unit quaternions (w, x, y, z)."""
    q = quats / np.linalg.norm(quats, axis=1, keepdims=True)
    a, b = q[:-1], q[1:]
    # conj(a) * b: the rotation from one step to the next, in the body frame
    w = a[:, 0] * b[:, 0] + (a[:, 1:] * b[:, 1:]).sum(1)
    v = a[:, :1] * b[:, 1:] - b[:, :1] * a[:, 1:] - np.cross(a[:, 1:], b[:, 1:])
    v *= np.where(w < 0, -1.0, 1.0)[:, None]  # the shorter way round
    norm = np.linalg.norm(v, axis=1, keepdims=True)
    angle = 2.0 * np.arctan2(norm, np.abs(w)[:, None])
    rates = np.where(norm > 1e-12, v / np.maximum(norm, 1e-12) * angle, 2.0 * v) / dt
    return np.concatenate([rates, rates[-1:]]) if len(rates) else np.zeros((len(q), 3))


def velocities_from_positions(qpos: np.ndarray, dt: float) -> np.ndarray:
    """[T, 29] joint velocities estimated from [T, 30] joint positions by forward differences
    (the last step repeats the one before)."""
    if len(qpos) < 2:
        return np.zeros((len(qpos), NV), dtype=np.float32)
    diff = np.diff(qpos, axis=0) / dt
    diff = np.concatenate([diff, diff[-1:]])
    linear = diff[:, : KETTLE_QUAT.start]  # every hinge and slide, the robot, the kettle's xyz
    return np.concatenate([linear, _quaternion_rates(qpos[:, KETTLE_QUAT], dt)], axis=1).astype(np.float32)


def state_from_relay(observations: np.ndarray, dt: float) -> np.ndarray:
    """[T, 89] from BeT's relay-kitchen observations [T, 60] (or [T, 30])."""
    positions = observations[:, :NQ]
    return np.concatenate([positions, positions, velocities_from_positions(positions, dt)], axis=1)


def state_from_minari(observations: np.ndarray) -> np.ndarray:
    """[T, 89] from FrankaKitchen-v1's 59-D observation."""
    robot_q, robot_v = observations[:, 0:9], observations[:, 9:18]
    object_q, object_v = observations[:, 18:39], observations[:, 39:59]
    positions = np.concatenate([robot_q, object_q], axis=1)
    return np.concatenate([positions, positions, robot_v, object_v], axis=1)


def minari_observation(states: np.ndarray) -> np.ndarray:
    """[T, 59] FrankaKitchen-v1's observation from [T, 89] states (the noisy positions the
    policy saw, the true velocities): what an export to Minari writes."""
    obs, qvel = states[:, :NQ], states[:, 2 * NQ : 2 * NQ + NV]
    return np.concatenate([obs[:, :9], qvel[:, :9], obs[:, 9:], qvel[:, 9:]], axis=1)


def completed_in_order(states: np.ndarray, parts: dict[str, np.ndarray] | None = None) -> list[str]:
    """The tasks completed somewhere in `states` [T, 89], in the order they were first completed.
    A Minari kitchen episode's `achieved_goal/<task>` and `desired_goal/<task>` entries decide
    the tasks they name (as the env does), the joints the others."""
    done = task_completion(states).astype(bool)
    for t, task in enumerate(TASKS):
        achieved, desired = (
            (parts or {}).get(f"achieved_goal/{task}"),
            (parts or {}).get(f"desired_goal/{task}"),
        )
        if achieved is not None and desired is not None and len(achieved) == len(states):
            done[:, t] = np.linalg.norm(achieved - desired, axis=-1) < COMPLETION_THRESHOLD
    first = np.where(done.any(0), done.argmax(0), len(states))
    return [TASKS[t] for t in sorted(np.flatnonzero(done.any(0)), key=lambda t: first[t])]


def import_episode(format: str, episode: dict[str, Any]) -> dict[str, Any]:
    """An imported episode (`data.foreign`) with the kitchen state, and the tasks it completed
    (in order, from its joints) as our recordings carry them; a label it came with is kept."""
    observations, path = episode["state"], episode["path"]
    dims = observations.shape[1]
    dt = 1.0 / float(episode["metadata"]["fps"])
    if format == "bet" and dims in RELAY_DIMS:
        state = state_from_relay(observations, dt)
    elif format == "minari" and dims == MINARI_DIM:
        state = state_from_minari(observations)
    elif dims == STATE_DIM:
        state = observations
    else:
        wanted = {"bet": f"{RELAY_DIMS} (BeT relay kitchen)", "minari": f"{MINARI_DIM} (FrankaKitchen-v1)"}
        raise RecordingError(path, f"{format} kitchen observations have {dims} dims; expected "
                                   f"{wanted.get(format, '')} or the project's {STATE_DIM}")  # fmt: skip
    parts = episode.get("observation_parts") or {}
    tasks = completed_in_order(state, parts)
    extra = dict(episode["metadata"].get("extra") or {})
    goal_tasks = sorted(k.split("/", 1)[1] for k in parts if k.startswith("desired_goal/"))
    if goal_tasks:
        extra.setdefault("tasks_to_complete", goal_tasks)  # the Minari env's task list
    extra.setdefault("tasks_completed", tasks)
    extra.setdefault("label", multi_hot(tasks))
    extra.setdefault("outcome", {"score": float(len(tasks))})
    metadata = {**episode["metadata"], "extra": extra}
    episode = {k: v for k, v in episode.items() if k != "observation_parts"}
    return {**episode, "state": state.astype(np.float32), "metadata": metadata}
