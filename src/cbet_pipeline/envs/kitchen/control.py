"""A Cartesian controller for the Franka arm of the kitchen: damped least squares on `end_effector`.

The env's action is a joint-velocity command relative to the last *observed* (noisy) joint
positions: the actuator target becomes `observed + 2 * action * dt`. So the controller keeps
its own joint target `q_cmd`, moves it by the damped-least-squares step that brings the end
effector toward a Cartesian target, and returns the action that puts the actuators exactly on
`q_cmd`. Holding a target is then an action like any other (a zero action lets the arm sag),
and integrating the step from `q_cmd` rather than from the measured joints removes the
steady sag under gravity. The controller reads the simulator's true state: the scripted
agent is privileged, the policy is not.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cbet_pipeline.envs.rendering import mujoco

ARM = slice(0, 7)
FINGERS = slice(7, 9)
FINGER_OPEN, FINGER_CLOSED = 0.04, 0.0


def rotation_error(current: np.ndarray, target: np.ndarray) -> np.ndarray:
    """World-frame rotation vector taking rotation matrix `current` to `target` (both [3, 3])."""
    q_current, q_target, q_error = np.empty(4), np.empty(4), np.empty(4)
    mujoco.mju_mat2Quat(q_current, current.reshape(9))
    mujoco.mju_mat2Quat(q_target, target.reshape(9))
    conj = np.empty(4)
    mujoco.mju_negQuat(conj, q_current)
    mujoco.mju_mulQuat(q_error, q_target, conj)
    velocity = np.empty(3)
    mujoco.mju_quat2Vel(velocity, q_error, 1.0)
    return velocity


def rotation_about(axis: np.ndarray, angle: float) -> np.ndarray:
    """[3, 3] rotation by `angle` about the unit `axis` (world frame)."""
    quat, matrix = np.empty(4), np.empty(9)
    mujoco.mju_axisAngle2Quat(quat, np.asarray(axis, np.float64), float(angle))
    mujoco.mju_quat2Mat(matrix, quat)
    return matrix.reshape(3, 3)


@dataclass(frozen=True)
class ControllerConfig:
    damping: float = 0.05  # lambda of the damped least squares
    max_speed: float = 0.6  # m/s of the end effector
    max_turn: float = 2.0  # rad/s of the end effector
    rotation_weight: float = 0.3  # metres per radian: how much orientation errors count
    posture_gain: float = 0.05  # null-space pull toward the rest posture, per step
    max_lead: float = 0.15  # rad the joint target may lead the measured joints (anti wind-up)
    max_joint_speed: float = 1.6  # rad/s per joint in joint-space moves


class ArmController:
    """Joint-velocity actions that servo `end_effector` to a Cartesian pose and the fingers to a width."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, dt: float, position_bounds: np.ndarray,
                 config: ControllerConfig | None = None):  # fmt: skip
        """`position_bounds` [9, 2]: the env's own clip of the actuator targets (joint 6 may not go
        below 0 there, although the model allows it); the tighter of it and the joint ranges is used."""
        self.model, self.data, self.dt = model, data, float(dt)
        self.config = config or ControllerConfig()
        self.site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, "end_effector")
        bounds = np.asarray(position_bounds, np.float64)[:9]
        self.lower = np.maximum(model.jnt_range[:9, 0], bounds[:, 0])
        self.upper = np.minimum(model.jnt_range[:9, 1], bounds[:, 1])
        self._jac_pos = np.zeros((3, model.nv))
        self._jac_rot = np.zeros((3, model.nv))
        self.rest = None
        self.q_cmd = None

    def reset(self) -> None:
        """Start from where the arm is (call after the env's reset)."""
        self.q_cmd = self.data.qpos[:9].copy()
        self.rest = self.data.qpos[ARM].copy()

    @property
    def position(self) -> np.ndarray:
        return self.data.site_xpos[self.site].copy()

    @property
    def rotation(self) -> np.ndarray:
        return self.data.site_xmat[self.site].reshape(3, 3).copy()

    def action(self, observed_qpos: np.ndarray, position: np.ndarray, rotation: np.ndarray, finger: float,
               speed: float = 1.0) -> np.ndarray:  # fmt: skip
        """The [9] action (in [-1, 1]) that moves toward the pose at `speed` x the configured speeds."""
        assert self.q_cmd is not None, "reset the controller first"
        c = self.config
        error_pos = np.asarray(position) - self.position
        error_rot = rotation_error(self.rotation, rotation)
        step_pos = self.dt * c.max_speed * speed
        step_rot = self.dt * c.max_turn * speed
        n = np.linalg.norm(error_pos)
        if n > step_pos:
            error_pos *= step_pos / n
        r = np.linalg.norm(error_rot)
        if r > step_rot:
            error_rot *= step_rot / r
        mujoco.mj_jacSite(self.model, self.data, self._jac_pos, self._jac_rot, self.site)
        jac = np.vstack([self._jac_pos[:, ARM], c.rotation_weight * self._jac_rot[:, ARM]])
        error = np.concatenate([error_pos, c.rotation_weight * error_rot])
        q = self.data.qpos[ARM]
        free = np.ones(7, bool)
        for _ in range(2):  # joints pinned at a limit and pushed further are dropped, then re-solved
            j = jac[:, free]
            inverse = j.T @ np.linalg.inv(j @ j.T + c.damping**2 * np.eye(6))
            dq = np.zeros(7)
            dq[free] = inverse @ error
            null = np.eye(int(free.sum())) - inverse @ j
            dq[free] += null @ (c.posture_gain * (self.rest - q)[free])
            target = self.q_cmd[ARM] + dq
            pinned = ((target <= self.lower[ARM]) & (dq < 0)) | ((target >= self.upper[ARM]) & (dq > 0))
            if not (pinned & free).any():
                break
            free &= ~pinned
        self.q_cmd[ARM] = np.clip(self.q_cmd[ARM] + dq, self.lower[ARM], self.upper[ARM])
        self.q_cmd[ARM] = np.clip(self.q_cmd[ARM], q - c.max_lead, q + c.max_lead)
        return self._action(observed_qpos, finger)

    def joint_action(
        self, observed_qpos: np.ndarray, joints: np.ndarray, finger: float, speed: float = 1.0
    ) -> np.ndarray:
        """The [9] action that moves the arm's joint target toward `joints` [7] (a posture), at
        most `max_joint_speed` x `speed` rad/s per joint: a reset between tasks."""
        assert self.q_cmd is not None, "reset the controller first"
        step = self.dt * self.config.max_joint_speed * speed
        q = self.data.qpos[ARM]
        self.q_cmd[ARM] = q + np.clip(np.asarray(joints) - q, -step, step)
        return self._action(observed_qpos, finger)

    def _action(self, observed_qpos: np.ndarray, finger: float) -> np.ndarray:
        """The action that puts the actuators on `q_cmd`. Fully closed or open fingers are driven
        at full speed into their limit instead: the env clips the target there, so the grip force
        stays the same whatever noise is added to the action (a proportional squeeze of a bar
        would lose most of its force to an N(0, 0.1) action noise, and the handle slips)."""
        self.q_cmd[FINGERS] = finger
        action = np.clip((self.q_cmd - np.asarray(observed_qpos)[:9]) / (2 * self.dt), -1.0, 1.0)
        if finger <= FINGER_CLOSED:
            action[FINGERS] = -1.0
        elif finger >= FINGER_OPEN:
            action[FINGERS] = 1.0
        return action
