"""Figures of an evaluation: each rollout's path against its goal, and conditioned vs achieved modes."""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from cbet_pipeline.envs.task import DatasetDescription  # noqa: E402
from cbet_pipeline.evaluation.goals import GoalSet  # noqa: E402
from cbet_pipeline.evaluation.metrics import confusion_columns  # noqa: E402
from cbet_pipeline.evaluation.rollout import RolloutResult  # noqa: E402


def _mode_label(mode: int) -> str:
    return f"m{mode}" if mode >= 0 else "none"


def _draw_probe_path(
    ax, trace: np.ndarray, start: np.ndarray, goal: np.ndarray, task: DatasetDescription
) -> None:
    dims = list(task.probe_dims[:2])
    if not dims:  # nothing probed: the trace is empty
        ax.text(0.5, 0.5, "no probe dimensions", ha="center", va="center", transform=ax.transAxes, fontsize=7)
        return
    if len(dims) == 1:  # one dimension over time against the goal's value
        ax.plot(trace[:, 0])
        ax.axhline(goal[dims[0]], ls="--")
        return
    ax.plot(trace[:, 0], trace[:, 1], lw=1)
    ax.plot(*trace[0, :2], "o", ms=4)
    ax.plot(*trace[-1, :2], "s", ms=4)
    ax.plot(goal[dims[0]], goal[dims[1]], "x", ms=7, color="k")
    ax.set_xlabel(task.state_names[dims[0]], fontsize=7)
    ax.set_ylabel(task.state_names[dims[1]], fontsize=7)


def plot_trajectories(
    result: RolloutResult, goal_set: GoalSet, task: DatasetDescription, max_rollouts: int = 12
) -> plt.Figure:
    """One panel per rollout, drawn by the dataset's `draw_rollout` (block push: top down, the
    targets, the goal's block poses as ghosts and the block paths); without one, the path of
    the first two probe dimensions against the goal's."""
    if result.trace is None:
        raise ValueError("rollout result has no trajectories (trace)")
    n = min(max_rollouts, result.num_rollouts)
    if n < 1:
        raise ValueError("no rollouts to plot")
    ncols = min(4, n)
    nrows = math.ceil(n / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(3.1 * ncols, 3.3 * nrows), squeeze=False)
    for i, ax in enumerate(axes.flat):
        if i >= n:
            ax.axis("off")
            continue
        g = int(result.goal_index[i])
        trace = result.trace[i, : int(result.steps[i]) + 1]
        start = result.initial_obs[i] if result.initial_obs is not None else goal_set.initial_state[g]
        if task.draw_rollout is not None:
            task.draw_rollout(ax, trace, start, goal_set.final_state[g])
        else:
            _draw_probe_path(ax, trace, start, goal_set.final_state[g], task)
        ax.set_title(
            f"goal {g} ({goal_set.episode_name[g]})\nmode {_mode_label(int(result.goal_mode[i]))} -> "
            f"{_mode_label(int(result.achieved_mode[i]))}, score {result.score[i]:.1f}",
            fontsize=8,
        )
        ax.set_aspect("equal")
        ax.tick_params(labelsize=6)
    kind = "conditioned" if result.conditioned else "unconditional"
    fig.suptitle(
        f"{task.name}, {result.split} goals, {kind}: paths (o start, square end; dashed: goal)",
        fontsize=9,
    )
    fig.tight_layout()
    return fig


def plot_mode_confusion(
    matrix: np.ndarray, mode_names: tuple[str, ...], title: str = "goal mode vs achieved mode"
) -> plt.Figure:
    """Row-normalised heat map with the raw counts written in each cell."""
    matrix = np.asarray(matrix)
    m = len(mode_names)
    if matrix.shape != (m, m + 1):
        raise ValueError(f"confusion matrix must be {(m, m + 1)}, got {matrix.shape}")
    if m == 0:  # a dataset without play modes
        fig = plt.figure(figsize=(4, 1.5))
        fig.text(0.5, 0.5, f"{title}\n(no play modes)", ha="center", va="center", fontsize=9)
        return fig
    totals = matrix.sum(axis=1, keepdims=True)
    fraction = np.divide(matrix, totals, out=np.zeros(matrix.shape, dtype=np.float64), where=totals > 0)
    fig, ax = plt.subplots(figsize=(7.5, 3.6))
    image = ax.imshow(fraction, cmap="Blues", vmin=0.0, vmax=1.0)
    for r in range(matrix.shape[0]):
        for c in range(matrix.shape[1]):
            color = "white" if fraction[r, c] > 0.6 else "black"
            ax.text(c, r, str(int(matrix[r, c])), ha="center", va="center", color=color, fontsize=9)
    ax.set_xticks(range(matrix.shape[1]), list(confusion_columns(m)))
    ax.set_yticks(range(m), [f"m{k}: {name} (n={int(totals[k, 0])})" for k, name in enumerate(mode_names)],
                  fontsize=7)  # fmt: skip
    ax.set_xlabel("achieved mode")
    ax.set_ylabel("goal mode")
    ax.set_title(title)
    fig.colorbar(image, ax=ax, label="fraction of the row")
    fig.tight_layout()
    return fig
