"""Multimodal block pushing in MuJoCo with the Gymnasium API, as the paper and the authors define it (docs/design.md).

A cylindrical pusher moves on a table at 10 Hz; each action shifts the pusher's position
target by a small clipped 2-D step. Two blocks start near y = -0.2, two square targets lie
near y = +0.2. Either block may go to either target in either order, so the task has four
modes. The episode ends when both blocks sit in distinct targets.
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from cbet_pipeline.envs.blockpush.scene import scene_xml
from cbet_pipeline.envs.rendering import make_renderer, mujoco

ENV_ID = "cbet_pipeline/BlockPushMultimodal-v0"  # registered with Gymnasium by this package
CAMERA_NAMES = ("overhead", "front")

# Index layout of the 16-D state observation.
OBS_BLOCK0 = slice(0, 3)  # x, y, yaw
OBS_BLOCK1 = slice(3, 6)
OBS_EFFECTOR = slice(6, 8)  # x, y
OBS_EFFECTOR_TARGET = slice(8, 10)
OBS_TARGET0 = slice(10, 13)  # x, y, yaw
OBS_TARGET1 = slice(13, 16)
OBS_BLOCKS_XY = np.array([0, 1, 3, 4])
OBS_DIM = 16
OBS_NAMES = (
    "block0_x", "block0_y", "block0_yaw",
    "block1_x", "block1_y", "block1_yaw",
    "effector_x", "effector_y",
    "effector_target_x", "effector_target_y",
    "target0_x", "target0_y", "target0_yaw",
    "target1_x", "target1_y", "target1_yaw",
)  # fmt: skip


@dataclass(frozen=True)
class BlockPushConfig:
    """Geometry and timing of the task; defaults follow the authors' block-push environment."""

    control_hz: float = 10.0
    physics_timestep: float = 0.005
    max_action: float = 0.03  # metres the pusher target moves per step, per axis
    in_target_radius: float = 0.05
    workspace_center_x: float = 0.4
    block_y: float = -0.2
    target_y: float = 0.2
    # Each block and each target has a nominal slot (x = centre -+ slot_offset: index 0 on the
    # left) and a uniform random shift of up to the given range, as in the IBC task.
    slot_offset: float = 0.1
    block_shift: float = 0.03
    target_shift: float = 0.02
    block_y_range: float = 0.03
    target_y_range: float = 0.02
    min_block_separation: float = 0.10
    min_target_separation: float = 0.12
    block_yaw_range: float = np.pi / 4
    target_yaw_range: float = np.pi / 8
    effector_start: tuple[float, float] = (0.3, -0.4)
    effector_start_noise: float = 0.02
    effector_bounds: tuple[float, float, float, float] = (0.05, 0.75, -0.5, 0.45)  # x0 x1 y0 y1
    max_episode_steps: int = 300


def blocks_in_targets(obs: np.ndarray, radius: float = 0.05) -> np.ndarray:
    """For each block, the index of the target it sits in, or -1 (vectorised over `obs[..., 16]`)."""
    obs = np.asarray(obs)
    blocks = np.stack([obs[..., 0:2], obs[..., 3:5]], axis=-2)  # [..., 2 blocks, 2]
    targets = np.stack([obs[..., 10:12], obs[..., 13:15]], axis=-2)  # [..., 2 targets, 2]
    dist = np.linalg.norm(blocks[..., :, None, :] - targets[..., None, :, :], axis=-1)
    inside = dist < radius
    nearest = np.argmin(dist, axis=-1)
    return np.where(inside.any(axis=-1), nearest, -1)


def score_from_assignment(block_target: np.ndarray) -> np.ndarray:
    """Fraction of blocks in *distinct* targets: 0, 0.5 or 1 (the task's unconditional score)."""
    block_target = np.asarray(block_target)
    b0, b1 = block_target[..., 0], block_target[..., 1]
    count = (b0 >= 0).astype(np.float64) + (b1 >= 0).astype(np.float64)
    count = np.where((b0 >= 0) & (b0 == b1), 1.0, count)  # both in one target counts once
    return count / 2.0


def goal_score(block_target: np.ndarray, goal_block_target: np.ndarray) -> np.ndarray:
    """Fraction of the goal's (block, target) pairs achieved: 0, 0.5 or 1 (the paper's block-push score)."""
    achieved = np.asarray(block_target)
    goal = np.asarray(goal_block_target)
    hits = (achieved == goal) & (goal >= 0)
    return hits.sum(axis=-1) / 2.0


class BlockPushMultimodalEnv(gym.Env):
    """Two blocks, two targets, a planar pusher; state observation of 16 floats."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}

    def __init__(
        self,
        render_mode: str | None = None,
        camera_size: tuple[int, int] | int = 96,
        cameras: tuple[str, ...] = CAMERA_NAMES,
        config: BlockPushConfig | None = None,
    ):
        self.config = config or BlockPushConfig()
        if isinstance(camera_size, int):
            camera_size = (camera_size, camera_size)
        self.camera_height, self.camera_width = int(camera_size[0]), int(camera_size[1])
        unknown = set(cameras) - set(CAMERA_NAMES)
        if unknown:
            raise ValueError(f"unknown cameras {sorted(unknown)}; available: {CAMERA_NAMES}")
        self.cameras = tuple(cameras)
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self.render_mode = render_mode

        self.model = mujoco.MjModel.from_xml_string(
            scene_xml(self.camera_width, self.camera_height, self.config.physics_timestep)
        )
        self.data = mujoco.MjData(self.model)
        self.frame_skip = int(round(1.0 / (self.config.control_hz * self.config.physics_timestep)))
        self._renderer: mujoco.Renderer | None = None

        m = self.model
        self._block_qpos = [
            [m.joint(f"block{i}_{a}").qposadr[0] for a in ("x", "y", "yaw")] for i in range(2)
        ]
        self._block_qvel = [[m.joint(f"block{i}_{a}").dofadr[0] for a in ("x", "y", "yaw")] for i in range(2)]
        self._pusher_qpos = [m.joint("pusher_x").qposadr[0], m.joint("pusher_y").qposadr[0]]
        self._target_mocap = [m.body(f"target{i}").mocapid[0] for i in range(2)]
        self._target_yaw = np.zeros(2)

        high = np.full(OBS_DIM, np.inf, dtype=np.float32)
        self.observation_space = gym.spaces.Box(-high, high, dtype=np.float32)
        a = self.config.max_action
        self.action_space = gym.spaces.Box(-a, a, shape=(2,), dtype=np.float32)
        self._steps = 0

    # ----------------------------------------------------------------- state
    def _obs(self) -> np.ndarray:
        q = self.data.qpos
        obs = np.empty(OBS_DIM, dtype=np.float32)
        for i in range(2):
            obs[3 * i : 3 * i + 3] = q[self._block_qpos[i]]
        obs[6:8] = q[self._pusher_qpos]
        obs[8:10] = self.data.ctrl[:2]
        for i in range(2):
            obs[10 + 3 * i : 12 + 3 * i] = self.data.mocap_pos[self._target_mocap[i], :2]
            obs[12 + 3 * i] = self._target_yaw[i]
        obs[[2, 5]] = (obs[[2, 5]] + np.pi) % (2 * np.pi) - np.pi  # wrap block yaw
        return obs

    def _info(self, obs: np.ndarray) -> dict:
        block_target = blocks_in_targets(obs, self.config.in_target_radius)
        score = float(score_from_assignment(block_target))
        return {"block_target": block_target, "score": score, "success": score == 1.0}

    def _sample_pair(self, center_y: float, x_shift: float, y_shift: float, min_sep: float) -> np.ndarray:
        c = self.config
        slots = c.workspace_center_x + np.array([-c.slot_offset, c.slot_offset])
        for _ in range(1000):
            xy = np.stack(
                [
                    slots + self.np_random.uniform(-x_shift, x_shift, size=2),
                    center_y + self.np_random.uniform(-y_shift, y_shift, size=2),
                ],
                axis=1,
            )
            if np.linalg.norm(xy[0] - xy[1]) >= min_sep:
                return xy
        raise RuntimeError("could not sample a separated pair; check the reset ranges")

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Random layout from `seed`; `options` may pin any of `block_poses` ([2, 3]: x, y, yaw),
        `target_poses` ([2, 3]) and `effector_xy` ([2]), e.g. to stage a test or a demo."""
        super().reset(seed=seed)
        c = self.config
        options = options or {}
        mujoco.mj_resetData(self.model, self.data)
        # Draw everything first so pinning one part leaves the others as `seed` makes them.
        blocks = self._sample_pair(c.block_y, c.block_shift, c.block_y_range, c.min_block_separation)
        targets = self._sample_pair(c.target_y, c.target_shift, c.target_y_range, c.min_target_separation)
        yaw = self.np_random.uniform(-c.block_yaw_range, c.block_yaw_range, size=2)
        target_yaw = self.np_random.uniform(-c.target_yaw_range, c.target_yaw_range, size=2)
        start = np.asarray(c.effector_start) + self.np_random.uniform(
            -c.effector_start_noise, c.effector_start_noise, size=2
        )
        if "block_poses" in options:
            poses = np.asarray(options["block_poses"], dtype=np.float64).reshape(2, 3)
            blocks, yaw = poses[:, :2], poses[:, 2]
        if "target_poses" in options:
            poses = np.asarray(options["target_poses"], dtype=np.float64).reshape(2, 3)
            targets, target_yaw = poses[:, :2], poses[:, 2]
        if "effector_xy" in options:
            start = np.asarray(options["effector_xy"], dtype=np.float64).reshape(2)
        self._target_yaw = target_yaw
        for i in range(2):
            self.data.qpos[self._block_qpos[i]] = (blocks[i, 0], blocks[i, 1], yaw[i])
            self.data.mocap_pos[self._target_mocap[i]] = (targets[i, 0], targets[i, 1], 0.001)
            half = self._target_yaw[i] / 2
            self.data.mocap_quat[self._target_mocap[i]] = (np.cos(half), 0, 0, np.sin(half))
        self.data.qpos[self._pusher_qpos] = start
        self.data.ctrl[:2] = start
        mujoco.mj_forward(self.model, self.data)
        self._steps = 0
        obs = self._obs()
        return obs, self._info(obs)

    def step(self, action):
        action = np.asarray(action, dtype=np.float64).reshape(2)
        if not np.all(np.isfinite(action)):
            raise ValueError(f"action must be finite, got {action}")
        c = self.config
        action = np.clip(action, -c.max_action, c.max_action)
        x0, x1, y0, y1 = c.effector_bounds
        target = self.data.ctrl[:2] + action
        self.data.ctrl[:2] = (np.clip(target[0], x0, x1), np.clip(target[1], y0, y1))
        mujoco.mj_step(self.model, self.data, nstep=self.frame_skip)
        self._steps += 1
        obs = self._obs()
        info = self._info(obs)
        terminated = bool(info["success"])
        truncated = self._steps >= c.max_episode_steps
        return obs, float(terminated), terminated, truncated, info

    # ------------------------------------------------------------- rendering
    def _ensure_renderer(self) -> mujoco.Renderer:
        if self._renderer is None:
            self._renderer = make_renderer(self.model, self.camera_height, self.camera_width)
        return self._renderer

    def render_camera(self, camera: str) -> np.ndarray:
        """One camera's RGB image, uint8 [H, W, 3]."""
        renderer = self._ensure_renderer()
        renderer.update_scene(self.data, camera=camera)
        return renderer.render()

    def metres_per_pixel(self, camera: str) -> float:
        """The table-plane width one pixel covers at the image centre: where the camera's optical
        axis meets the table, 2 d tan(fovy / 2) / image height (d: distance along the axis)."""
        # the scene's cameras hang on the world body: model frame = world frame
        cam = self.model.camera(camera)
        position, axis = self.model.cam_pos[cam.id], -self.model.cam_mat0[cam.id].reshape(3, 3)[:, 2]
        if axis[2] >= 0:
            raise ValueError(f"camera {camera!r} does not look down at the table")
        distance = position[2] / -axis[2]
        return float(2 * distance * np.tan(np.radians(self.model.cam_fovy[cam.id]) / 2) / self.camera_height)

    def render_cameras(self) -> dict[str, np.ndarray]:
        """Every configured camera's RGB image, keyed by camera name."""
        return {name: self.render_camera(name) for name in self.cameras}

    def render(self):
        if self.render_mode == "rgb_array":
            return self.render_camera(self.cameras[0])
        return None

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
