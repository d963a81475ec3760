"""The comparison's summary: per-method means with Student-t intervals over seeds."""

from __future__ import annotations

import hashlib
import json
import math
from typing import Any

import numpy as np
import pandas as pd
from scipy.stats import t

from cbet_pipeline.comparison.methods import SeedRecord
from cbet_pipeline.evaluation.goals import GoalSet
from cbet_pipeline.metrics import markdown_rows

SUMMARY_METRICS = ("heldout_goal_score", "heldout_goal_fraction", "train_goal_score", "heldout_mode_entropy",
                   "heldout_success_rate")  # fmt: skip


def mean_ci95(values) -> tuple[float, float, float]:
    """(mean, low, high) of a Student-t 95% interval for the mean; a single value has no interval."""
    x = np.asarray([v for v in values if v is not None and not math.isnan(v)], dtype=np.float64)
    if len(x) == 0:
        return float("nan"), float("nan"), float("nan")
    mean = float(x.mean())
    if len(x) == 1:
        return mean, float("nan"), float("nan")
    half = float(t.ppf(0.975, len(x) - 1) * x.std(ddof=1) / math.sqrt(len(x)))
    return mean, mean - half, mean + half


def summary_table(records: list[SeedRecord], method_order: list[str] | None = None,
                  paper_scores: dict[str, float | None] | None = None) -> pd.DataFrame:  # fmt: skip
    """One row per method: mean held-out score with its 95% CI, train-goal score, mode entropy,
    and the paper's figure for the method where `paper_scores` has one."""
    paper_scores = paper_scores or {}
    methods = method_order or sorted({r.method for r in records})
    rows = []
    for method in methods:
        mine = [r for r in records if r.method == method]
        if not mine:
            continue
        mean, low, high = mean_ci95([r.metrics.get("heldout_goal_score") for r in mine])
        rows.append({
            "method": method,
            "seeds": len(mine),
            "heldout_goal_score": mean,
            "ci95_low": low,
            "ci95_high": high,
            "heldout_goal_fraction": mean_ci95([r.metrics.get("heldout_goal_fraction") for r in mine])[0],
            "train_goal_score": mean_ci95([r.metrics.get("train_goal_score") for r in mine])[0],
            "heldout_mode_entropy": mean_ci95([r.metrics.get("heldout_mode_entropy") for r in mine])[0],
            "heldout_success_rate": mean_ci95([r.metrics.get("heldout_success_rate") for r in mine])[0],
            "paper": float("nan") if paper_scores.get(method) is None else float(paper_scores[method]),
            "per_seed_heldout": " ".join(f"{r.metrics.get('heldout_goal_score', float('nan')):.3f}"
                                         for r in sorted(mine, key=lambda r: r.seed)),
        })  # fmt: skip
    return pd.DataFrame(rows)


def table_markdown(table: pd.DataFrame) -> str:
    header = ["method", "seeds", "held-out score (mean)", "95% CI", "train-goal score", "mode entropy (bits)",
              "per seed", "paper"]  # fmt: skip
    rows = []
    for r in table.itertuples(index=False):
        ci = "n/a" if math.isnan(r.ci95_low) else f"[{r.ci95_low:.3f}, {r.ci95_high:.3f}]"
        paper = "n/a" if math.isnan(r.paper) else f"{r.paper:.2f}"
        # no play modes
        entropy = "n/a" if math.isnan(r.heldout_mode_entropy) else f"{r.heldout_mode_entropy:.2f}"
        rows.append([r.method, r.seeds, f"{r.heldout_goal_score:.3f}", ci, f"{r.train_goal_score:.3f}", entropy,
                     r.per_seed_heldout, paper])  # fmt: skip
    return markdown_rows(header, rows) + "\n"


NOT_IDENTIFYING = ("seeds", "parallel_seeds")  # keys of `common` that say what to run, not what is compared


def comparison_id(common: dict[str, Any], data_fingerprint: str, goal_sets: dict[str, GoalSet]) -> str:
    """Identifies one comparison: its shared settings, its data and its goal sets. Which seeds
    run, and how many at once, are not part of it: more seeds extend the same comparison."""
    common = {k: v for k, v in common.items() if k not in NOT_IDENTIFYING}
    blob = json.dumps({"common": common, "data": data_fingerprint,
                       "goals": {k: g.episode_name for k, g in goal_sets.items()}}, sort_keys=True, default=str)  # fmt: skip
    return hashlib.sha256(blob.encode()).hexdigest()[:12]
