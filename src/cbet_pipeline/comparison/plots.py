"""The comparison's chart."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402


def plot_comparison(
    table: pd.DataFrame, title: str = "goal-conditioned score per method", max_score: float = 1.0
):
    """Bars of the mean held-out goal score with 95% intervals, train-goal score beside them,
    on the dataset's own scale (0 to `max_score`); the paper's figure as a tick where known."""
    fig, ax = plt.subplots(figsize=(1.6 * max(len(table), 3) + 1.5, 3.8))
    x = np.arange(len(table))
    mean = table["heldout_goal_score"].to_numpy()
    low = np.nan_to_num(mean - table["ci95_low"].to_numpy())
    high = np.nan_to_num(table["ci95_high"].to_numpy() - mean)
    ax.bar(x - 0.2, mean, 0.4, yerr=[low, high], capsize=4, label="held-out goals (95% CI over seeds)")
    ax.bar(x + 0.2, table["train_goal_score"], 0.4, color="0.7", label="training goals")
    if "paper" in table and table["paper"].notna().any():
        ax.scatter(x - 0.2, table["paper"], marker="_", s=600, color="black", zorder=3, label="paper")
    ax.set_xticks(x, table["method"], rotation=15)
    ax.set_ylim(0, 1.05 * max_score)
    ax.set_ylabel(f"goal score (of {max_score:g})")
    ax.set_title(title)
    ax.legend(fontsize=8, loc="upper right")
    fig.tight_layout()
    return fig
