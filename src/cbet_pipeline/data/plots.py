"""Figures of a play dataset, for a person to check it at a glance."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pyarrow as pa  # noqa: E402

from cbet_pipeline.data.tables import column_to_numpy  # noqa: E402


def plot_blockpush_play(steps: pa.Table, episodes: pa.Table, max_episodes: int = 24) -> plt.Figure:
    """Top-down block paths of some episodes, one colour per play mode, and the mode counts."""
    state = column_to_numpy(steps, "state")
    first = episodes.column("first_row").to_numpy()
    length = episodes.column("length").to_numpy()
    mode = episodes.column("mode").to_numpy()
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
