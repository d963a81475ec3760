"""Numbers from a set of rollouts: goal score, success, per-mode score, mode entropy, confusion.

The metric names carry a caller-chosen prefix ("heldout" for validation goals, "train" for
training goals) so both can be logged side by side in one MLflow run. The names are the
same for every dataset; `<prefix>_goal_fraction` is the score over its maximum, so block
push (0-1) and kitchen (0-4) sit in one table. Modes are the dataset description's play
modes (none: no per-mode numbers, entropy NaN).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pandas as pd

from cbet_pipeline.evaluation.rollout import RolloutResult


def confusion_columns(num_modes: int) -> tuple[str, ...]:
    return (*(f"mode{m}" for m in range(num_modes)), "none")


def entropy_bits(labels: np.ndarray, num_classes: int) -> float:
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


def summarize(result: RolloutResult, num_modes: int, prefix: str = "heldout",
              outcome_metrics: Callable[..., dict[str, float]] | None = None) -> dict[str, float]:  # fmt: skip
    """Flat float metrics, e.g. `heldout_goal_score`, with the same names for every dataset;
    per-mode scores are NaN for modes no goal had, mode metrics NaN for a dataset without modes.
    `outcome_metrics` (the dataset description's) adds the dataset's own numbers, prefixed too."""
    p = f"{prefix}_" if prefix else ""
    score = result.score
    out = {
        f"{p}goal_score": float(score.mean()) if score.size else float("nan"),
        f"{p}goal_fraction": float(result.normalized_score.mean()) if score.size else float("nan"),
        f"{p}success_rate": float(result.success.mean()) if score.size else float("nan"),
    }
    for m in range(num_modes):
        sel = result.goal_mode == m
        out[f"{p}mode{m}_score"] = float(score[sel].mean()) if sel.any() else float("nan")
    reached = result.achieved_mode >= 0
    has_modes = num_modes > 0 and score.size > 0  # a dataset without play modes: the same names, NaN
    out[f"{p}mode_entropy"] = entropy_bits(result.achieved_mode, num_modes) if has_modes else float("nan")
    out[f"{p}mode_match_rate"] = (
        float((result.achieved_mode == result.goal_mode).mean()) if has_modes else float("nan")
    )
    out[f"{p}no_mode_rate"] = float((~reached).mean()) if has_modes else float("nan")
    out[f"{p}mean_steps"] = float(result.steps.mean()) if score.size else float("nan")
    out[f"{p}rollouts"] = float(result.num_rollouts)
    out[f"{p}env_steps_per_s"] = float(result.env_steps_per_s)
    if outcome_metrics is not None and score.size:
        extra = outcome_metrics(
            result.outcome, result.goal_outcome, result.first_reached, result.goal_first_reached
        )
        out.update({f"{p}{k}": float(v) for k, v in extra.items()})
    return out


def condition_names(kinds: list[str], modes: np.ndarray, mode_names: tuple[str, ...]) -> list[str]:
    """Each goal's condition: its kind, and the mode its frames show where they show one ("route:left")."""
    return [
        kind if m < 0 or m >= len(mode_names) else f"{kind}:{mode_names[m]}" for kind, m in zip(kinds, modes)
    ]


def kind_metrics(result: RolloutResult, goal_kinds: list[str], prefix: str = "heldout") -> dict[str, float]:
    """`<prefix>_<kind>_goal_score` per goal kind (fork road: route, goal_area)."""
    p = f"{prefix}_" if prefix else ""
    kind = np.asarray(goal_kinds, dtype=object)[result.goal_index]
    return {f"{p}{k}_goal_score": float(result.score[kind == k].mean()) for k in dict.fromkeys(goal_kinds)}


def condition_outcomes(result: RolloutResult, goal_kinds: list[str]) -> pd.DataFrame:
    """Per goal kind (rows): its rollouts, how many completed each outcome its goals show
    (columns; 0 where no goal of the kind shows it), the summed and the mean score. The
    visual kitchen's single-task kinds read as the paper's Table 4 (successes of trials), its
    long-horizon kinds as Table 5 (each task of the pair, tasks per run)."""
    kind = np.asarray(goal_kinds, dtype=object)[result.goal_index]
    return outcomes_by_kind(kind, result.goal_outcome, result.outcome, result.score, result.outcome_names)


def outcomes_by_kind(kind: np.ndarray, goal_outcome: np.ndarray, outcome: np.ndarray, score: np.ndarray,
                     outcome_names: tuple[str, ...]) -> pd.DataFrame:  # fmt: skip
    """`condition_outcomes` from per-rollout arrays (each rollout's goal kind [N], goal outcome and
    outcome [N, A], score [N]): what a saved rollouts table gives back."""
    kind, score = np.asarray(kind, dtype=object), np.asarray(score, np.float64)
    wanted_all, done_all = np.asarray(goal_outcome) > 0, np.asarray(outcome) > 0
    rows = []
    for k in dict.fromkeys(kind.tolist()):
        sel = kind == k
        wanted = wanted_all[sel].any(axis=0)
        done = (done_all[sel] & wanted_all[sel]).sum(axis=0)
        rows.append({"kind": k, "rollouts": int(sel.sum()),
                     **{name: int(done[a]) for a, name in enumerate(outcome_names) if wanted[a]},
                     "score_sum": float(score[sel].sum()), "score": float(score[sel].mean())})  # fmt: skip
    table = pd.DataFrame(rows).set_index("kind")
    counts = [c for c in table.columns if c not in ("rollouts", "score_sum", "score")]
    table[counts] = table[counts].fillna(0).astype(int)
    return table


def condition_confusion(
    result: RolloutResult, conditions: list[str], mode_names: tuple[str, ...]
) -> pd.DataFrame:
    """Rollouts per goal condition (rows) and the mode achieved (columns, and "none"), with the mean score."""
    per_rollout = np.asarray(conditions, dtype=object)[result.goal_index]
    names = (*mode_names, "none")
    achieved = np.where((result.achieved_mode >= 0) & (result.achieved_mode < len(mode_names)),
                        result.achieved_mode, len(mode_names))  # fmt: skip
    rows = []
    for condition in dict.fromkeys(conditions):
        sel = per_rollout == condition
        counts = np.bincount(achieved[sel], minlength=len(names))
        rows.append({"condition": condition, **dict(zip(names, counts.tolist())), "total": int(sel.sum()),
                     "score": float(result.score[sel].mean())})  # fmt: skip
    return pd.DataFrame(rows).set_index("condition")


def mode_confusion(result: RolloutResult, num_modes: int) -> np.ndarray:
    """Counts [M, M + 1]: rows the goal's (conditioned) mode, columns the achieved mode and "none"."""
    rows = np.asarray(result.goal_mode)
    cols = np.where(result.achieved_mode >= 0, result.achieved_mode, num_modes)
    keep = (rows >= 0) & (rows < num_modes)
    matrix = np.zeros((num_modes, num_modes + 1), dtype=np.int64)
    np.add.at(matrix, (rows[keep], cols[keep]), 1)
    return matrix


def confusion_frame(matrix: np.ndarray, mode_names: tuple[str, ...]) -> pd.DataFrame:
    """The confusion counts as a labelled DataFrame (`.to_csv()` / `.to_markdown()` ready)."""
    matrix = np.asarray(matrix)
    m = len(mode_names)
    if matrix.shape != (m, m + 1):
        raise ValueError(f"confusion matrix must be {(m, m + 1)}, got {matrix.shape}")
    frame = pd.DataFrame(matrix, columns=list(confusion_columns(m)))
    frame.insert(0, "goal_mode_name", list(mode_names))
    frame.insert(0, "goal_mode", [f"mode{k}" for k in range(m)])
    frame["total"] = matrix.sum(axis=1)
    return frame


def outcome_table(goal_names: list[str], conditioned: RolloutResult, unconditional: RolloutResult | None,
                  seen: np.ndarray) -> pd.DataFrame:  # fmt: skip
    """Goals by outcome, one row per goal (`goal_names[k]`): its rollouts' mean score with the
    goal, with the goal removed (when run), and whether the training play ever reached that
    outcome (`seen` [E, A], the training episodes' outcomes)."""
    seen_rows = {tuple(o) for o in np.asarray(seen).tolist()}
    rows = []
    for k, name in enumerate(goal_names):
        mine = conditioned.goal_index == k
        row = {"goal": name, "in_training_play": tuple(conditioned.goal_outcome[mine][0].tolist()) in seen_rows,
               "rollouts": int(mine.sum()), "score": float(conditioned.score[mine].mean())}  # fmt: skip
        if unconditional is not None:
            row["goal_removed_score"] = float(unconditional.score[unconditional.goal_index == k].mean())
        rows.append(row)
    return pd.DataFrame(rows).set_index("goal")


def outcome_table_metrics(table: pd.DataFrame, prefix: str) -> dict[str, float]:
    """`<prefix>_unseen_goal_score` and `<prefix>_seen_goal_score`: the per-outcome table's mean
    score over outcomes the training play never reached, and over those it did (NaN when none)."""
    seen = table["in_training_play"].astype(bool)
    score = table["score"] * table["rollouts"]
    return {
        f"{prefix}_{name}_goal_score": (
            float(score[rows].sum() / table["rollouts"][rows].sum()) if rows.any() else float("nan")
        )
        for name, rows in (("unseen", ~seen), ("seen", seen))
    }
