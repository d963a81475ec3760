"""Figures of an evaluation: where the blocks went versus where the goal wanted them."""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from cbet_pipeline.envs.blockpush.play_agent import MODE_NAMES, NUM_MODES  # noqa: E402
from cbet_pipeline.envs.blockpush.scene import (  # noqa: E402
    BLOCK_COLORS,
    BLOCK_HALF_SIZE,
    TARGET_COLORS,
    TARGET_HALF_SIZE,
)
from cbet_pipeline.evaluation.goals import GoalSet  # noqa: E402
from cbet_pipeline.evaluation.metrics import CONFUSION_COLUMNS  # noqa: E402
from cbet_pipeline.evaluation.rollout import RolloutResult  # noqa: E402


def _rgb(color: str) -> tuple[float, float, float]:
    r, g, b = (float(v) for v in color.split()[:3])
    return r, g, b


def _square(ax: plt.Axes, x: float, y: float, yaw: float, half: float, **kwargs) -> None:
    ax.add_patch(
        Rectangle((x - half, y - half), 2 * half, 2 * half, angle=float(np.degrees(yaw)),
                  rotation_point="center", **kwargs)
    )  # fmt: skip


def _mode_label(mode: int) -> str:
    return f"m{mode}" if mode >= 0 else "none"


def plot_trajectories(result: RolloutResult, goal_set: GoalSet, max_rollouts: int = 12) -> plt.Figure:
    """One top-down panel per rollout: targets, the goal's block poses (ghosts) and the block paths."""
    if result.block_xy is None:
        raise ValueError("rollout result has no block trajectories (block_xy)")
    n = min(max_rollouts, result.num_rollouts)
    if n < 1:
        raise ValueError("no rollouts to plot")
    ncols = min(4, n)
    nrows = math.ceil(n / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(3.1 * ncols, 3.3 * nrows), squeeze=False)
    block_rgb = [_rgb(c) for c in BLOCK_COLORS]
    target_rgb = [_rgb(c) for c in TARGET_COLORS]
    for i, ax in enumerate(axes.flat):
        if i >= n:
            ax.axis("off")
            continue
        g = int(result.goal_index[i])
        goal = goal_set.final_state[g]
        for t in range(2):
            x, y, yaw = goal[10 + 3 * t : 13 + 3 * t]
            _square(ax, x, y, yaw, TARGET_HALF_SIZE, facecolor=target_rgb[t], edgecolor="none", alpha=0.6)
        path = result.block_xy[i, : int(result.steps[i]) + 1]
        for b in range(2):
            x, y, yaw = goal[3 * b : 3 * b + 3]
            _square(ax, x, y, yaw, BLOCK_HALF_SIZE, facecolor=(*block_rgb[b], 0.25),
                    edgecolor=block_rgb[b], linestyle="--", lw=1.0)  # fmt: skip
            xy = path[:, 2 * b : 2 * b + 2]
            ax.plot(xy[:, 0], xy[:, 1], "-", color=block_rgb[b], lw=1.3)
            ax.plot(xy[0, 0], xy[0, 1], "o", color=block_rgb[b], ms=4)
            ax.plot(xy[-1, 0], xy[-1, 1], "s", color=block_rgb[b], ms=5, mec="k", mew=0.6)
        ax.set_title(
            f"goal {g} ({goal_set.episode_name[g]})\nmode {_mode_label(int(result.goal_mode[i]))} -> "
            f"{_mode_label(int(result.achieved_mode[i]))}, score {result.score[i]:.1f}",
            fontsize=8,
        )
        ax.set_xlim(0.1, 0.7)
        ax.set_ylim(-0.32, 0.32)
        ax.set_aspect("equal")
        ax.tick_params(labelsize=6)
    kind = "conditioned" if result.conditioned else "unconditional"
    fig.suptitle(
        f"{result.split} goals, {kind}: block paths (o start, square end; dashed ghosts: goal poses)",
        fontsize=9,
    )
    fig.tight_layout()
    return fig


def plot_mode_confusion(matrix: np.ndarray, title: str = "goal mode vs achieved mode") -> plt.Figure:
    """Row-normalised heat map with the raw counts written in each cell."""
    matrix = np.asarray(matrix)
    if matrix.shape != (NUM_MODES, NUM_MODES + 1):
        raise ValueError(f"confusion matrix must be {(NUM_MODES, NUM_MODES + 1)}, got {matrix.shape}")
    totals = matrix.sum(axis=1, keepdims=True)
    fraction = np.divide(matrix, totals, out=np.zeros(matrix.shape, dtype=np.float64), where=totals > 0)
    fig, ax = plt.subplots(figsize=(7.5, 3.6))
    image = ax.imshow(fraction, cmap="Blues", vmin=0.0, vmax=1.0)
    for r in range(matrix.shape[0]):
        for c in range(matrix.shape[1]):
            color = "white" if fraction[r, c] > 0.6 else "black"
            ax.text(c, r, str(int(matrix[r, c])), ha="center", va="center", color=color, fontsize=9)
    ax.set_xticks(range(matrix.shape[1]), list(CONFUSION_COLUMNS))
    ax.set_yticks(range(NUM_MODES), [f"m{m}: {name} (n={int(totals[m, 0])})" for m, name in enumerate(MODE_NAMES)],
                  fontsize=7)  # fmt: skip
    ax.set_xlabel("achieved mode")
    ax.set_ylabel("goal mode")
    ax.set_title(title)
    fig.colorbar(image, ax=ax, label="fraction of the row")
    fig.tight_layout()
    return fig
