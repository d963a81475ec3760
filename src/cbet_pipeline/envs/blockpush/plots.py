"""Block-push figures: recorded play at a glance, and one rollout's block paths against its goal."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pyarrow as pa  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from cbet_pipeline.data.episodes import Episodes  # noqa: E402
from cbet_pipeline.data.tables import column_to_numpy  # noqa: E402
from cbet_pipeline.envs.blockpush.scene import (  # noqa: E402
    BLOCK_COLORS,
    BLOCK_HALF_SIZE,
    TARGET_COLORS,
    TARGET_HALF_SIZE,
)


def _rgb(color: str) -> tuple[float, float, float]:
    r, g, b = (float(v) for v in color.split()[:3])
    return r, g, b


def _square(ax: plt.Axes, x: float, y: float, yaw: float, half: float, **kwargs) -> None:
    ax.add_patch(
        Rectangle((x - half, y - half), 2 * half, 2 * half, angle=float(np.degrees(yaw)),
                  rotation_point="center", **kwargs)
    )  # fmt: skip


def draw_rollout(ax: plt.Axes, trace: np.ndarray, start_state: np.ndarray, goal_state: np.ndarray) -> None:
    """Top-down: the targets, the goal's block poses (dashed ghosts) and each block's path
    (`trace` [T, 4]: block0 xy, block1 xy; o start, square end)."""
    block_rgb = [_rgb(c) for c in BLOCK_COLORS]
    target_rgb = [_rgb(c) for c in TARGET_COLORS]
    for t in range(2):
        x, y, yaw = goal_state[10 + 3 * t : 13 + 3 * t]
        _square(ax, x, y, yaw, TARGET_HALF_SIZE, facecolor=target_rgb[t], edgecolor="none", alpha=0.6)
    for b in range(2):
        x, y, yaw = goal_state[3 * b : 3 * b + 3]
        _square(ax, x, y, yaw, BLOCK_HALF_SIZE, facecolor=(*block_rgb[b], 0.25),
                edgecolor=block_rgb[b], linestyle="--", lw=1.0)  # fmt: skip
        xy = trace[:, 2 * b : 2 * b + 2]
        ax.plot(xy[:, 0], xy[:, 1], "-", color=block_rgb[b], lw=1.3)
        ax.plot(xy[0, 0], xy[0, 1], "o", color=block_rgb[b], ms=4)
        ax.plot(xy[-1, 0], xy[-1, 1], "s", color=block_rgb[b], ms=5, mec="k", mew=0.6)
    ax.set_xlim(0.1, 0.7)
    ax.set_ylim(-0.32, 0.32)


def plot_play(steps: pa.Table, episodes: pa.Table, max_episodes: int = 24) -> plt.Figure:
    """Top-down block paths of some episodes, one colour per play mode, and the mode counts."""
    state = column_to_numpy(steps, "state")
    view = Episodes.of(episodes)
    first, length, mode = view.first_row, view.length, view.mode
    names = episodes.column("mode_name").to_pylist()
    fig, (ax, bars) = plt.subplots(1, 2, figsize=(11, 4.8), gridspec_kw={"width_ratios": [1.3, 1]})
    colors = plt.get_cmap("tab10")
    for e in range(min(max_episodes, len(first))):
        s = state[first[e] : first[e] + length[e]]
        c = colors(int(mode[e]) % 10) if mode[e] >= 0 else "grey"
        ax.plot(s[:, 0], s[:, 1], "-", color=c, lw=1.2, alpha=0.8)
        ax.plot(s[:, 3], s[:, 4], "--", color=c, lw=1.2, alpha=0.8)
        ax.plot(s[-1, [10, 13]], s[-1, [11, 14]], "s", color="k", ms=5, alpha=0.3)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("block paths (solid: block0, dashed: block1; squares: targets)")
    modes, counts = np.unique(mode, return_counts=True)
    labels = [next(n for n, m in zip(names, mode) if m == k) or str(k) for k in modes]
    bars.barh(range(len(modes)), counts, color=[colors(int(k) % 10) for k in modes])
    bars.set_yticks(range(len(modes)), labels, fontsize=8)
    bars.set_xlabel("episodes")
    bars.set_title("episodes per play mode")
    fig.tight_layout()
    return fig
