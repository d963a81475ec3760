"""Rollout videos with the goal drawn in, so a viewer sees at once where the blocks should go.

The goal's block poses are added to the rendered scene as translucent "ghost" blocks in the
blocks' colours. The overlay lives only in the visual scene (`mjvScene`), never in the
model, so it cannot touch the physics of the rollout it shows.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cbet_pipeline.envs.blockpush.env import OBS_DIM, BlockPushMultimodalEnv
from cbet_pipeline.envs.blockpush.scene import BLOCK_COLORS, BLOCK_HALF_SIZE
from cbet_pipeline.envs.rendering import make_renderer, mujoco
from cbet_pipeline.recording.video import VideoWriter

GOAL_MARKER_ALPHA = 0.4
_BLOCK_RGB = np.array([[float(v) for v in c.split()[:3]] for c in BLOCK_COLORS], dtype=np.float32)


def add_goal_markers(scene: mujoco.MjvScene, goal_state: np.ndarray, alpha: float = GOAL_MARKER_ALPHA) -> int:
    """Append one translucent box per block at its pose in `goal_state` (16-D); returns geoms added."""
    goal_state = np.asarray(goal_state, dtype=np.float64).reshape(OBS_DIM)
    if scene.ngeom + 2 > scene.maxgeom:
        raise RuntimeError(f"scene is full ({scene.ngeom}/{scene.maxgeom} geoms): no room for goal markers")
    size = np.full(3, BLOCK_HALF_SIZE, dtype=np.float64)
    for b in range(2):
        x, y, yaw = goal_state[3 * b : 3 * b + 3]
        c, s = np.cos(yaw), np.sin(yaw)
        mat = np.array([c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0])
        # A hair above the real block's height so the ghost is not z-fighting with it.
        pos = np.array([x, y, BLOCK_HALF_SIZE + 1e-3])
        rgba = np.append(_BLOCK_RGB[b], np.float32(alpha)).astype(np.float32)
        mujoco.mjv_initGeom(scene.geoms[scene.ngeom], int(mujoco.mjtGeom.mjGEOM_BOX), size, pos, mat, rgba)
        scene.ngeom += 1
    return 2


class GoalOverlayRenderer:
    """Renders one camera of a block-push model with optional goal markers (own GL context)."""

    def __init__(self, model: mujoco.MjModel, height: int, width: int, camera: str = "overhead"):
        self.camera = camera
        self.height, self.width = int(height), int(width)
        self._renderer: mujoco.Renderer | None = make_renderer(model, self.height, self.width)

    def render(self, data: mujoco.MjData, goal_state: np.ndarray | None = None) -> np.ndarray:
        """RGB uint8 [H, W, 3] of the current state; ghosts of the goal's blocks when given."""
        if self._renderer is None:
            raise RuntimeError("renderer is closed")
        self._renderer.update_scene(data, camera=self.camera)
        if goal_state is not None:
            add_goal_markers(self._renderer.scene, goal_state)
        return self._renderer.render()

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None


class GoalVideoRecorder:
    """One rollout's MP4: a frame per `capture()` call, with the goal drawn in."""

    def __init__(
        self,
        model: mujoco.MjModel,
        path: str | Path,
        goal_state: np.ndarray | None,
        size: int,
        fps: float,
        camera: str = "overhead",
        crf: int = 18,
    ):
        if size % 2:
            raise ValueError(f"video size must be even for yuv420p H.264, got {size}")
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.goal_state = None if goal_state is None else np.asarray(goal_state, dtype=np.float32)
        self._renderer = GoalOverlayRenderer(model, size, size, camera)
        self._writer = VideoWriter(self.path, size, size, fps, codec="libx264", crf=crf)

    @property
    def frames_written(self) -> int:
        return self._writer.frames_written

    def capture(self, env: BlockPushMultimodalEnv) -> None:
        self._writer.write(self._renderer.render(env.data, self.goal_state))

    def close(self) -> Path:
        """Finish the file (an unclosed MP4 is unreadable) and free the GL context."""
        self._writer.close()
        self._renderer.close()
        return self.path


def goal_video(
    env: BlockPushMultimodalEnv, path: str | Path, goal_state: np.ndarray | None, size: int, fps: float
) -> GoalVideoRecorder:
    """The simulator's goal video: the overhead camera with the goal's blocks drawn in."""
    return GoalVideoRecorder(env.model, path, goal_state, size, fps)
