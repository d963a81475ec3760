"""Fork-road rollout videos: the live camera beside the goal's frame, so a viewer sees which route was asked for."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cbet_pipeline.envs.fork.env import ForkRoadConfig, ForkRoadEnv
from cbet_pipeline.recording.video import VideoWriter


class ForkGoalVideo:
    """One rollout's MP4: [live camera | goal frame] per `capture()`."""

    def __init__(self, env: ForkRoadEnv, path: str | Path, goal_state: np.ndarray | None, size: int, fps: float,
                 crf: int = 18):  # fmt: skip
        if size % 2:
            raise ValueError(f"video size must be even for yuv420p H.264, got {size}")
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._camera = ForkRoadEnv(camera_size=size, config=env.fork)  # its own viewer, at the video's size
        self._goal = np.zeros((size, size, 3), np.uint8)
        if goal_state is not None:  # the goal's frame, drawn once in a scratch env put in the goal state
            self._camera.reset(options={"state": goal_state})
            self._goal = self._camera.render_camera().copy()
        self._writer = VideoWriter(self.path, 2 * size, size, fps, codec="libx264", crf=crf)

    def capture(self, env: ForkRoadEnv) -> None:
        car, live = self._camera.vehicle, env.vehicle
        car.position, car.heading, car.speed = live.position.copy(), live.heading, live.speed
        self._writer.write(np.concatenate([self._camera.render_camera(), self._goal], axis=1))

    def close(self) -> Path:
        """Finish the file (an unclosed MP4 is unreadable)."""
        self._writer.close()
        self._camera.close()
        return self.path


def goal_video(
    env: ForkRoadEnv, path: str | Path, goal_state: np.ndarray | None, size: int, fps: float
) -> ForkGoalVideo:
    return ForkGoalVideo(env, path, goal_state, size, fps)


__all__ = ["ForkGoalVideo", "ForkRoadConfig", "goal_video"]
