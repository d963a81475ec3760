"""Numbers from a set of rollouts: goal score, success, per-mode score, mode entropy, confusion.

The metric names carry a caller-chosen prefix ("heldout" for validation goals, "train" for
training goals) so both can be logged side by side in one MLflow run.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from cbet_pipeline.envs.blockpush.play_agent import MODE_NAMES, NUM_MODES
from cbet_pipeline.evaluation.rollout import RolloutResult

CONFUSION_COLUMNS = (*(f"mode{m}" for m in range(NUM_MODES)), "none")


def entropy_bits(labels: np.ndarray, num_classes: int = NUM_MODES) -> float:
    """Entropy in bits of the empirical distribution of `labels` in 0..num_classes-1 (others ignored).

    NaN when no label is valid: "no mode reached" is not a zero-entropy distribution.
    """
    labels = np.asarray(labels).reshape(-1)
    labels = labels[(labels >= 0) & (labels < num_classes)]
    if labels.size == 0:
        return float("nan")
    p = np.bincount(labels, minlength=num_classes) / labels.size
    p = p[p > 0]
    return float(-(p * np.log2(p)).sum()) + 0.0  # + 0.0 turns -0.0 into 0.0


def summarize(result: RolloutResult, prefix: str = "heldout") -> dict[str, float]:
    """Flat float metrics, e.g. `heldout_goal_score`; per-mode scores are NaN for modes no goal had."""
    p = f"{prefix}_" if prefix else ""
    score = result.score
    out = {
        f"{p}goal_score": float(score.mean()) if score.size else float("nan"),
        f"{p}success_rate": float(result.success.mean()) if score.size else float("nan"),
    }
    for m in range(NUM_MODES):
        sel = result.goal_mode == m
        out[f"{p}mode{m}_score"] = float(score[sel].mean()) if sel.any() else float("nan")
    reached = result.achieved_mode >= 0
    out[f"{p}mode_entropy"] = entropy_bits(result.achieved_mode)
    out[f"{p}mode_match_rate"] = (
        float((result.achieved_mode == result.goal_mode).mean()) if score.size else float("nan")
    )
    out[f"{p}no_mode_rate"] = float((~reached).mean()) if score.size else float("nan")
    out[f"{p}mean_steps"] = float(result.steps.mean()) if score.size else float("nan")
    out[f"{p}rollouts"] = float(result.num_rollouts)
    out[f"{p}env_steps_per_s"] = float(result.env_steps_per_s)
    return out


def mode_confusion(result: RolloutResult) -> np.ndarray:
    """Counts [4, 5]: rows the goal's (conditioned) mode, columns the achieved mode 0..3 and "none"."""
    rows = np.asarray(result.goal_mode)
    cols = np.where(result.achieved_mode >= 0, result.achieved_mode, NUM_MODES)
    keep = (rows >= 0) & (rows < NUM_MODES)
    matrix = np.zeros((NUM_MODES, NUM_MODES + 1), dtype=np.int64)
    np.add.at(matrix, (rows[keep], cols[keep]), 1)
    return matrix


def confusion_frame(matrix: np.ndarray) -> pd.DataFrame:
    """The confusion counts as a labelled DataFrame (`.to_csv()` / `.to_markdown()` ready)."""
    matrix = np.asarray(matrix)
    if matrix.shape != (NUM_MODES, NUM_MODES + 1):
        raise ValueError(f"confusion matrix must be {(NUM_MODES, NUM_MODES + 1)}, got {matrix.shape}")
    frame = pd.DataFrame(matrix, columns=list(CONFUSION_COLUMNS))
    frame.insert(0, "goal_mode_name", list(MODE_NAMES))
    frame.insert(0, "goal_mode", [f"mode{m}" for m in range(NUM_MODES)])
    frame["total"] = matrix.sum(axis=1)
    return frame
