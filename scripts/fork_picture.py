"""The picture of docs/fork.md: the whole fork road as highway-env draws it, and the 96 px camera
frames a drive on each route sees.

    .venv/bin/python scripts/fork_picture.py docs/images/fork_routes.png
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from PIL import Image

from cbet_pipeline.envs.fork.collect import drive_episode
from cbet_pipeline.envs.fork.driver import DriverConfig
from cbet_pipeline.envs.fork.env import ForkRoadConfig, ForkRoadEnv
from cbet_pipeline.envs.fork.road import ForkGeometry


def overview(width: int = 960) -> np.ndarray:
    """The road seen from far above, the car parked at its middle (2.9 px per metre)."""
    g = ForkGeometry()
    height = int(width * (2 * g.branch_offset + 20) / (g.end_x + 10))
    config = ForkRoadConfig(view_metres=g.end_x + 10, centering=(0.5, 0.5))
    env = ForkRoadEnv(camera_size=width, config=config)
    env.reset(options={"state": np.array([g.end_x / 2, 0, 0, 0, 0, 0, 0, 0, 0, 0])})
    frame = env.render_camera()  # square: crop the band the road occupies
    env.close()
    top = (width - height) // 2
    return frame[top : top + height]


def route_frames(route: int, count: int = 8, size: int = 96) -> np.ndarray:
    """`count` frames spread over one scripted drive on `route`, side by side."""
    env = ForkRoadEnv(camera_size=size)
    frames: list[np.ndarray] = []
    drive_episode(env, seed=route, max_steps=350, agent=DriverConfig(), route=route,
                  on_step=lambda t, s, a: frames.append(env.render_camera()))  # fmt: skip
    env.close()
    picks = np.linspace(0, len(frames) - 1, count).round().astype(int)
    return np.concatenate(
        [np.pad(frames[i], ((2, 2), (2, 2), (0, 0)), constant_values=255) for i in picks], axis=1
    )


def main(out: str) -> None:
    strips = [route_frames(0), route_frames(1)]
    width = strips[0].shape[1]
    top = np.asarray(Image.fromarray(overview()).resize((width, int(width * 0.3))))
    picture = np.concatenate([top, np.full((6, width, 3), 255, np.uint8), *strips], axis=0)
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    Image.fromarray(picture).save(out)
    print(out, picture.shape)


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "docs/images/fork_routes.png")
