"""Kitchen rollout videos: the live camera beside a still of the goal's final state.

The goal still is rendered once, from a scratch `MjData` put in the goal's true joint
positions, so the rollout's own physics is never touched.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cbet_pipeline.envs.kitchen.env import (
    NQ,
    QPOS_DIMS,
    VIDEO_FRAME_GROUPS,
    KitchenEnv,
    kitchen_camera,
    scene_option,
)
from cbet_pipeline.envs.rendering import make_small_frame_renderer, mujoco
from cbet_pipeline.recording.video import VideoWriter


class KitchenGoalVideo:
    """One rollout's MP4: [live camera | goal still] per `capture()`."""

    def __init__(self, env: KitchenEnv, path: str | Path, goal_state: np.ndarray | None, size: int, fps: float,
                 camera: str = "front_left", crf: int = 18):  # fmt: skip
        if size % 2:
            raise ValueError(f"video size must be even for yuv420p H.264, got {size}")
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.camera = camera
        self._option = scene_option(VIDEO_FRAME_GROUPS)  # the robot's visual meshes, for people
        model = env.model
        self._renderer: mujoco.Renderer | None = make_small_frame_renderer(model, size, size)
        self._goal = np.zeros((size, size, 3), np.uint8)
        if goal_state is not None:
            scratch = mujoco.MjData(model)
            scratch.qpos[:NQ] = np.asarray(goal_state, np.float64)[QPOS_DIMS[0] : QPOS_DIMS[-1] + 1]
            mujoco.mj_forward(model, scratch)
            self._renderer.update_scene(scratch, camera=kitchen_camera(camera), scene_option=self._option)
            self._goal = self._renderer.render().copy()
        self._writer = VideoWriter(self.path, 2 * size, size, fps, codec="libx264", crf=crf)

    def capture(self, env: KitchenEnv) -> None:
        assert self._renderer is not None, "video is closed"
        self._renderer.update_scene(env.data, camera=kitchen_camera(self.camera), scene_option=self._option)
        self._writer.write(np.concatenate([self._renderer.render(), self._goal], axis=1))

    def close(self) -> Path:
        """Finish the file (an unclosed MP4 is unreadable) and free the GL context."""
        self._writer.close()
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        return self.path


def goal_video(
    env: KitchenEnv, path: str | Path, goal_state: np.ndarray | None, size: int, fps: float
) -> KitchenGoalVideo:
    return KitchenGoalVideo(env, path, goal_state, size, fps)
