"""The paper's real-robot evaluation (its Tables 4 and 5) as the visual kitchen's goal kinds.

Single-task conditionals: a goal is the last frames of a recorded sequence that did one task
from the neutral pose (the knobs: either burner; the oven door: the hinge cabinet; the
microwave door; the pot: the kettle). Long-horizon conditionals: the last frames of a sequence
that did two tasks in a given order (oven -> pot, microwave -> oven, pot -> microwave). Every
rollout starts from the neutral pose, as the paper's; a goal's score is how many of its tasks
the rollout completed (so a single-task goal scores its success, a long-horizon one 0 to 2).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pandas as pd

from cbet_pipeline.envs.kitchen.env import TASKS, task_completion
from cbet_pipeline.envs.task import GoalKind


def tasks_in_order(states: np.ndarray) -> tuple[str, ...]:
    """The tasks an episode's states [T, 89] completed, in the order it first completed them."""
    done = task_completion(np.asarray(states))  # [T, 7]
    ever = done.any(axis=0)
    first = done.argmax(axis=0)
    return tuple(TASKS[t] for t in sorted(np.flatnonzero(ever), key=lambda t: first[t]))


@dataclass(frozen=True)
class EpisodeThatDid:
    """A goal kind's `window_end`: the episode's last step if it completed exactly one of
    `plans` (its tasks, in that order, nothing else), else -1. A dataclass, not a closure: the
    description travels to spawned workers (a comparison's parallel seeds) by pickle."""

    plans: frozenset[tuple[str, ...]]

    def __call__(self, states: np.ndarray) -> int:
        return len(states) - 1 if tasks_in_order(states) in self.plans else -1


def episode_that_did(*plans: tuple[str, ...]) -> Callable[[np.ndarray], int]:
    return EpisodeThatDid(frozenset(tuple(p) for p in plans))


# Table 4: trials knobs 20, the others 10 each (shares 2 : 1 : 1 : 1 of the goals, the same rollouts per goal)
SINGLE_TASK_KINDS = (
    GoalKind("knobs", share=2, window_end=episode_that_did(("bottom burner",), ("top burner",))),
    GoalKind("oven_door", window_end=episode_that_did(("hinge cabinet",))),
    GoalKind("microwave_door", window_end=episode_that_did(("microwave",))),
    GoalKind("pot", window_end=episode_that_did(("kettle",))),
)
# Table 5: 10 trials each
LONG_HORIZON_KINDS = (
    GoalKind("oven_then_pot", window_end=episode_that_did(("hinge cabinet", "kettle"))),
    GoalKind("microwave_then_oven", window_end=episode_that_did(("microwave", "hinge cabinet"))),
    GoalKind("pot_then_microwave", window_end=episode_that_did(("kettle", "microwave"))),
)
PAPER_GOAL_KINDS = SINGLE_TASK_KINDS + LONG_HORIZON_KINDS


# The paper's multimodal C-BeT on its real kitchen (successes of trials; Table 5: each task of the pair)
PAPER_SINGLE_TASK = {"knobs": (3, 20), "oven_door": (9, 10), "microwave_door": (7, 10), "pot": (5, 10)}
PAPER_LONG_HORIZON = {
    "oven_then_pot": (5, 4, 10),
    "microwave_then_oven": (8, 8, 10),
    "pot_then_microwave": (4, 4, 10),
}
_PAIR_TASKS = {  # outcome columns (TASK_NAMES) of each pair, in its order
    "oven_then_pot": ("hinge_cabinet", "kettle"),
    "microwave_then_oven": ("microwave", "hinge_cabinet"),
    "pot_then_microwave": ("kettle", "microwave"),
}


# Every method of the paper's Tables 4 and 5 (its comparison stage's names), successes of trials
PAPER_METHODS_SINGLE_TASK = {
    "cbet": PAPER_SINGLE_TASK,
    "cbet_unimodal": {"knobs": (1, 20), "oven_door": (8, 10), "microwave_door": (4, 10), "pot": (0, 10)},
    "bet": {"knobs": (5, 20), "oven_door": (6, 10), "microwave_door": (1, 10), "pot": (0, 10)},
    "gofar": {"knobs": (0, 10), "oven_door": (0, 5), "microwave_door": (0, 5), "pot": (0, 5)},
}
PAPER_METHODS_LONG_HORIZON = {
    "cbet": PAPER_LONG_HORIZON,
    "cbet_unimodal": {
        "oven_then_pot": (1, 1, 10),
        "microwave_then_oven": (2, 0, 10),
        "pot_then_microwave": (8, 0, 10),
    },
    "bet": {"oven_then_pot": (6, 0, 10), "microwave_then_oven": (1, 6, 10), "pot_then_microwave": (0, 1, 10)},
}


def paper_method_tables(kind_scores: dict[str, dict[str, list[float]]], trials: dict[str, int]) -> str:
    """Tables 4 and 5 with a row per method, from each seed's mean score per goal kind
    (`kind_scores[method][kind]`, a seed each) and each kind's rollouts per seed (`trials`): the
    single tasks as successes of trials (the seeds' mean, each seed's in brackets), the pairs as
    tasks per run; the paper's row of the method beside where it has one."""

    def successes(method: str, kinds: list[str]) -> np.ndarray:  # [seeds, kinds]
        return np.array([[s * trials[k] for s in kind_scores[method][k]] for k in kinds]).T

    single = [k.name for k in SINGLE_TASK_KINDS if k.name in trials]
    pairs = [k.name for k in LONG_HORIZON_KINDS if k.name in trials]
    lines = [
        "| single task (Table 4) | " + " | ".join(single) + " | cumulative |",
        "|---" * (len(single) + 2) + "|",
    ]
    for method in kind_scores:
        done = successes(method, single)
        cells = [f"{m:.1f}/{trials[k]} ({', '.join(f'{x:.0f}' for x in done[:, i])})"
                 for i, (k, m) in enumerate(zip(single, done.mean(axis=0)))]  # fmt: skip
        total = done.sum(axis=1)
        cells.append(
            f"{total.mean():.1f}/{sum(trials[k] for k in single)} ({', '.join(f'{x:.0f}' for x in total)})"
        )
        lines.append(f"| {method} | " + " | ".join(cells) + " |")
        if paper := PAPER_METHODS_SINGLE_TASK.get(method):
            cumulative = [sum(x) for x in zip(*(paper[k] for k in single))]
            lines.append(f"| {method}, paper | " + " | ".join(f"{paper[k][0]}/{paper[k][1]}" for k in single)
                         + f" | {cumulative[0]}/{cumulative[1]} |")  # fmt: skip
    lines += ["", "| long horizon (Table 5), tasks per run | " + " | ".join(pairs) + " | all pairs |",
              "|---" * (len(pairs) + 2) + "|"]  # fmt: skip
    for method in kind_scores:
        per_seed = np.array([kind_scores[method][k] for k in pairs]).T  # [seeds, pairs]
        weights = np.array([trials[k] for k in pairs], np.float64)
        overall = per_seed @ weights / weights.sum()
        cells = [f"{m:.2f}" for m in per_seed.mean(axis=0)]
        cells.append(f"{overall.mean():.2f} ({', '.join(f'{x:.2f}' for x in overall)})")
        lines.append(f"| {method} | " + " | ".join(cells) + " |")
        if paper := PAPER_METHODS_LONG_HORIZON.get(method):
            runs = [(paper[k][0] + paper[k][1]) / paper[k][2] for k in pairs]
            n = [paper[k][2] for k in pairs]
            lines.append(f"| {method}, paper | " + " | ".join(f"{r:.2f}" for r in runs)
                         + f" | {np.dot(runs, n) / sum(n):.2f} |")  # fmt: skip
    return "\n".join(lines) + "\n"


def paper_tables(by_kind: pd.DataFrame) -> str:
    """Tables 4 and 5 in the paper's form (successes/trials; (first, second)/trials, tasks per
    run) from `evaluation.metrics.outcomes_by_kind`'s table, the paper's multimodal C-BeT beside."""
    single = [k.name for k in SINGLE_TASK_KINDS if k.name in by_kind.index]
    lines = ["| single task | ours | paper (multimodal C-BeT) |", "|---|---|---|"]
    for kind in single:
        row = by_kind.loc[kind]
        lines.append(
            f"| {kind} | {row['score_sum']:.0f}/{int(row['rollouts'])} | {'/'.join(map(str, PAPER_SINGLE_TASK[kind]))} |"
        )
    if single:
        done, trials = by_kind.loc[single, "score_sum"].sum(), by_kind.loc[single, "rollouts"].sum()
        lines.append(f"| cumulative | {done:.0f}/{trials} | 24/50 |")
    pairs = [k.name for k in LONG_HORIZON_KINDS if k.name in by_kind.index]
    lines += ["", "| long horizon | ours | paper (multimodal C-BeT) |", "|---|---|---|"]
    for kind in pairs:
        row = by_kind.loc[kind]
        first, second = (int(row.get(t, 0)) for t in _PAIR_TASKS[kind])
        a, b, n = PAPER_LONG_HORIZON[kind]
        lines.append(f"| {kind} | ({first}, {second})/{int(row['rollouts'])} | ({a}, {b})/{n} |")
    if pairs:
        per_run = by_kind.loc[pairs, "score_sum"].sum() / by_kind.loc[pairs, "rollouts"].sum()
        lines.append(f"| tasks per run | {per_run:.2f} | 1.1 |")
    return "\n".join(lines) + "\n"
