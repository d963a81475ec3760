"""Plots of a training run."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def plot_history(history: list[dict]):
    """Train and validation loss curves (total and its parts) over epochs."""
    keys = [
        k
        for k in ("loss", "class_loss", "offset_loss", "action_loss")
        if history and f"train_{k}" in history[-1]
    ]
    fig, axes = plt.subplots(1, max(len(keys), 1), figsize=(4.4 * max(len(keys), 1), 3.8), squeeze=False)
    epochs = [r["epoch"] for r in history]
    for ax, key in zip(axes[0], keys):
        for split, style in (("train", "-"), ("validation", "--")):
            values = [r.get(f"{split}_{key}") for r in history]
            if any(v is not None for v in values):
                ax.plot(epochs, values, style, label=split)
        ax.set_title(key.replace("_", " "))
        ax.set_xlabel("epoch")
        ax.set_yscale("log")
        ax.legend()
    fig.tight_layout()
    return fig
