"""Fork-road figures: the recorded drives at a glance, and one rollout's path against its goal."""

from __future__ import annotations

import functools

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pyarrow as pa  # noqa: E402

from cbet_pipeline.data.episodes import Episodes  # noqa: E402
from cbet_pipeline.data.tables import column_to_numpy  # noqa: E402
from cbet_pipeline.envs.fork.env import X, Y  # noqa: E402
from cbet_pipeline.envs.fork.road import ROUTE_NAMES, ForkGeometry, make_network  # noqa: E402

ROUTE_COLORS = ("goldenrod", "tab:blue")  # the branches' marker colours in the frames


@functools.cache
def _centre_lines() -> list[np.ndarray]:
    net = make_network(ForkGeometry())
    lanes = [lane for to in net.graph.values() for ls in to.values() for lane in ls]
    return [np.array([lane.position(s, 0.0) for s in np.linspace(0, lane.length, 40)]) for lane in lanes]


def _draw_road(ax: plt.Axes) -> None:
    g = ForkGeometry()
    for line in _centre_lines():
        ax.plot(line[:, 0], line[:, 1], "-", color="0.8", lw=6, zorder=0, solid_capstyle="butt")
    ax.axvspan(g.goal_x, g.end_x, color="tab:green", alpha=0.15, lw=0)
    ax.set_aspect("equal")
    ax.invert_yaxis()  # as the camera draws it: the left branch on top
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def draw_rollout(ax: plt.Axes, trace: np.ndarray, start_state: np.ndarray, goal_state: np.ndarray) -> None:
    """The road, the car's path (`trace` [T, 2]: x, y; o start) and the goal frame's position (star)."""
    _draw_road(ax)
    ax.plot(trace[:, 0], trace[:, 1], "-", color="k", lw=1.2)
    ax.plot(trace[0, 0], trace[0, 1], "o", color="k", ms=4)
    ax.plot(goal_state[X], goal_state[Y], "*", color="tab:red", ms=12)


def plot_play(steps: pa.Table, episodes: pa.Table, max_episodes: int = 60) -> plt.Figure:
    """Paths of some episodes coloured by the route driven, and the episodes per route."""
    state = column_to_numpy(steps, "state")
    view = Episodes.of(episodes)
    fig, (ax, bars) = plt.subplots(1, 2, figsize=(12, 4.2), gridspec_kw={"width_ratios": [2.4, 1]})
    _draw_road(ax)
    for e in range(min(max_episodes, len(view.first_row))):
        s = state[view.first_row[e] : view.first_row[e] + view.length[e]]
        mode = int(view.mode[e])
        ax.plot(
            s[:, X], s[:, Y], "-", color=ROUTE_COLORS[mode] if mode in (0, 1) else "grey", lw=0.8, alpha=0.7
        )
    ax.set_title("recorded drives (colour: route)")
    counts = [int((view.mode == m).sum()) for m in range(len(ROUTE_NAMES))]
    bars.bar(ROUTE_NAMES, counts, color=ROUTE_COLORS)
    bars.set_ylabel("episodes")
    bars.set_title("episodes per route")
    fig.tight_layout()
    return fig
