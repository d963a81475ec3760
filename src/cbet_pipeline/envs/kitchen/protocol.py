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
