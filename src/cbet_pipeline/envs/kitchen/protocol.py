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

import numpy as np

from cbet_pipeline.envs.kitchen.env import TASKS, task_completion
from cbet_pipeline.envs.task import GoalKind


def tasks_in_order(states: np.ndarray) -> tuple[str, ...]:
    """The tasks an episode's states [T, 89] completed, in the order it first completed them."""
    done = task_completion(np.asarray(states))  # [T, 7]
    ever = done.any(axis=0)
    first = done.argmax(axis=0)
    return tuple(TASKS[t] for t in sorted(np.flatnonzero(ever), key=lambda t: first[t]))


def episode_that_did(*plans: tuple[str, ...]) -> Callable[[np.ndarray], int]:
    """A goal kind's `window_end`: the episode's last step if it completed exactly one of
    `plans` (its tasks, in that order, nothing else), else -1."""
    wanted = {tuple(p) for p in plans}

    def window_end(states: np.ndarray) -> int:
        return len(states) - 1 if tasks_in_order(states) in wanted else -1

    return window_end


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
