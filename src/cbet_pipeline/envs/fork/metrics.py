"""What a fork-road state sequence achieved, and how it is scored against a goal (the paper's CARLA rule).

Outcome columns per state: (on the left branch, on the right branch, in the goal area, off
the road), each 0/1; over a trajectory, the most each reached (`outcome_once_reached`). A
goal's outcome is what its frames show: a frame on a branch says which route, the goal
area says "either". A rollout scores 1 when it reaches the goal area without leaving the
road, and, for a route goal, on that route alone.
"""

from __future__ import annotations

import numpy as np

from cbet_pipeline.envs.fork.env import IN_GOAL, OFF_ROAD, ON_LEFT, ON_RIGHT

OUTCOME_NAMES = ("left_route", "right_route", "goal_area", "off_road")
_LEFT, _RIGHT, _GOAL, _OFF = range(4)


def outcomes(states: np.ndarray) -> np.ndarray:
    """[..., 4] int flags of each state (vectorised over `states[..., D]`)."""
    states = np.asarray(states)
    return (states[..., [ON_LEFT, ON_RIGHT, IN_GOAL, OFF_ROAD]] > 0.5).astype(np.int64)


def goal_score(outcome: np.ndarray, goal_outcome: np.ndarray) -> np.ndarray:
    """[N] 0/1: the goal area reached on the road, on the goal's route when it shows one."""
    o, g = np.asarray(outcome), np.asarray(goal_outcome)
    arrived = (o[..., _GOAL] == 1) & (o[..., _OFF] == 0)
    shows_route = (g[..., _LEFT] + g[..., _RIGHT]) > 0
    same_route = (o[..., _LEFT] == g[..., _LEFT]) & (o[..., _RIGHT] == g[..., _RIGHT])
    return (arrived & (~shows_route | same_route)).astype(np.float64)


def is_goal(outcome: np.ndarray) -> np.ndarray:
    """[N] bool: an episode that arrived on the road by exactly one route can give goals."""
    o = np.asarray(outcome)
    return (o[..., _GOAL] == 1) & (o[..., _OFF] == 0) & ((o[..., _LEFT] + o[..., _RIGHT]) == 1)


def route_of(states: np.ndarray) -> np.ndarray:
    """[N] the route (0 left, 1 right) a state sequence [N, T, D] drove, -1 for neither or both."""
    states = np.asarray(states)
    visited = states[..., [ON_LEFT, ON_RIGHT]].max(axis=-2) > 0.5  # [N, 2]
    return np.where(visited.sum(axis=-1) == 1, visited.argmax(axis=-1), -1).astype(np.int64)


def route_window_end(states: np.ndarray) -> int:
    """The step in the middle of an episode's stretch on its branch (the route goal's last frame), or -1."""
    on_branch = np.flatnonzero((np.asarray(states)[:, [ON_LEFT, ON_RIGHT]] > 0.5).any(axis=1))
    return int(on_branch[len(on_branch) // 2]) if len(on_branch) else -1


def goal_area_window_end(states: np.ndarray) -> int:
    """The episode's last step, when it is in the goal area, else -1."""
    states = np.asarray(states)
    return len(states) - 1 if len(states) and states[-1, IN_GOAL] > 0.5 else -1
