"""Kitchen scores: how many of the goal's tasks a rollout completed, in any order, and the
numbers that show what it did beside that (per-task rates, extra tasks, the order)."""

from __future__ import annotations

import numpy as np

from cbet_pipeline.envs.kitchen.env import TASKS

TASK_NAMES = tuple(t.replace(" ", "_") for t in TASKS)


def goal_score(completed: np.ndarray, goal_completed: np.ndarray) -> np.ndarray:
    """[N] number of the goal's tasks the rollout completed (order ignored, extra tasks free)."""
    completed, goal_completed = np.asarray(completed) > 0, np.asarray(goal_completed) > 0
    return (completed & goal_completed).sum(axis=-1).astype(np.float64)


def tasks_label(completed: np.ndarray) -> str:
    """The tasks an outcome has done, joined by "+" (`none` for none)."""
    return (
        "+".join(name for name, done in zip(TASK_NAMES, np.asarray(completed) > 0, strict=True) if done)
        or "none"
    )


def is_goal(completed: np.ndarray) -> np.ndarray:
    """[N] an episode that completed exactly four tasks (its whole plan, nothing else) is a goal."""
    return (np.asarray(completed) > 0).sum(axis=-1) == 4


def is_goal_of_any_length(completed: np.ndarray) -> np.ndarray:
    """[N] an episode that completed one task or more can serve as a goal (the visual kitchen's
    play does one to four)."""
    return (np.asarray(completed) > 0).sum(axis=-1) >= 1


def goal_selectivity(completed: np.ndarray, goal_completed: np.ndarray) -> float:
    """How much more often a rollout completes a task when its goal has the task than when it
    does not, per task, averaged over the tasks seen both ways: 0 for a policy that ignores the
    goal (since extra tasks are free, the score alone cannot tell), 1 for one that does exactly
    the goal's tasks."""
    completed, goal_completed = np.asarray(completed) > 0, np.asarray(goal_completed) > 0
    gaps = [
        completed[goal_completed[:, t], t].mean() - completed[~goal_completed[:, t], t].mean()
        for t in range(goal_completed.shape[1])
        if goal_completed[:, t].any() and (~goal_completed[:, t]).any()
    ]
    return float(np.mean(gaps)) if gaps else float("nan")


def _order(first_reached: np.ndarray, tasks: np.ndarray) -> list[int]:
    return [int(t) for t in sorted(np.flatnonzero(tasks), key=lambda t: first_reached[t])]


def outcome_metrics(completed: np.ndarray, goal_completed: np.ndarray, first_reached: np.ndarray | None,
                    goal_first_reached: np.ndarray | None) -> dict[str, float]:  # fmt: skip
    """Per-task completion rates (over rollouts whose goal has the task), extra tasks per rollout,
    and how often the goal tasks a rollout did came in the goal's order (first-completion steps)."""
    completed, goal_completed = np.asarray(completed) > 0, np.asarray(goal_completed) > 0
    out: dict[str, float] = {}
    for t, name in enumerate(TASK_NAMES):
        wanted = goal_completed[:, t]
        out[f"{name}_rate"] = float(completed[wanted, t].mean()) if wanted.any() else float("nan")
    out["extra_tasks"] = (
        float((completed & ~goal_completed).sum(axis=1).mean()) if len(completed) else float("nan")
    )
    out["goal_selectivity"] = goal_selectivity(completed, goal_completed)
    if first_reached is None or goal_first_reached is None:
        return out
    same_order, first_same, comparable = 0, 0, 0
    for done, goal, reached, goal_reached in zip(
        completed, goal_completed, first_reached, goal_first_reached
    ):
        shared = done & goal
        if shared.sum() < 2:
            continue
        comparable += 1
        mine, theirs = _order(reached, shared), _order(goal_reached, shared)
        same_order += mine == theirs
        first_same += mine[0] == theirs[0]
    out["order_match_rate"] = same_order / comparable if comparable else float("nan")
    out["first_task_match_rate"] = first_same / comparable if comparable else float("nan")
    return out
