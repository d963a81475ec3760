"""Kitchen figures: the recorded play at a glance."""

from __future__ import annotations

import json

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pyarrow as pa  # noqa: E402

from cbet_pipeline.envs.kitchen.env import TASKS  # noqa: E402


def plot_play(steps: pa.Table, episodes: pa.Table) -> plt.Figure:
    """How often each task was planned and completed, the tasks completed per episode, and the lengths."""
    extras = [json.loads(m).get("extra", {}) for m in episodes.column("metadata_json").to_pylist()]
    planned = np.array([[t in x.get("plan", []) for t in TASKS] for x in extras], dtype=bool).reshape(
        -1, len(TASKS)
    )
    done = np.array([[t in x.get("tasks_completed", []) for t in TASKS] for x in extras],
                    dtype=bool).reshape(-1, len(TASKS))  # fmt: skip
    fig, (bars, per_episode, lengths) = plt.subplots(
        1, 3, figsize=(13, 4.2), gridspec_kw={"width_ratios": [1.4, 1, 1]}
    )
    y = np.arange(len(TASKS))
    bars.barh(y + 0.2, planned.sum(axis=0), height=0.4, label="planned", color="0.7")
    bars.barh(
        y - 0.2, (planned & done).sum(axis=0), height=0.4, label="completed as planned", color="tab:green"
    )
    bars.barh(y - 0.2, (~planned & done).sum(axis=0), left=(planned & done).sum(axis=0), height=0.4,
              label="completed unplanned", color="tab:red")  # fmt: skip
    bars.set_yticks(y, TASKS, fontsize=8)
    bars.set_xlabel("episodes")
    bars.legend(fontsize=7)
    bars.set_title("tasks per episode")
    per_episode.hist(done.sum(axis=1), bins=np.arange(-0.5, 8), color="tab:blue", rwidth=0.85)
    per_episode.set_xlabel("tasks completed in the episode")
    per_episode.set_title("completions")
    lengths.hist(episodes.column("length").to_numpy(), bins=20, color="tab:purple")
    lengths.set_xlabel("steps")
    lengths.set_title("episode lengths")
    fig.tight_layout()
    return fig
