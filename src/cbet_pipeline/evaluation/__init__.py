"""Goal-conditioned evaluation: goal sets from recorded episodes, batched rollouts, metrics, plots, videos.

Names are imported lazily (PEP 562) so that rollout worker processes, which only need the
env-stepping code, start without loading matplotlib and pandas.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

_EXPORTS = {
    "GoalSet": "goals",
    "achieved_modes": "goals",
    "build_goal_set": "goals",
    "CONFUSION_COLUMNS": "metrics",
    "confusion_frame": "metrics",
    "entropy_bits": "metrics",
    "mode_confusion": "metrics",
    "summarize": "metrics",
    "plot_mode_confusion": "plots",
    "plot_trajectories": "plots",
    "GoalOverlayRenderer": "render",
    "GoalVideoRecorder": "render",
    "add_goal_markers": "render",
    "EnvSlice": "rollout",
    "EnvSpec": "rollout",
    "PolicyProtocol": "rollout",
    "RolloutResult": "rollout",
    "RolloutWorkerError": "rollout",
    "run_rollouts": "rollout",
}

if TYPE_CHECKING:
    from cbet_pipeline.evaluation.goals import GoalSet, achieved_modes, build_goal_set
    from cbet_pipeline.evaluation.metrics import (
        CONFUSION_COLUMNS,
        confusion_frame,
        entropy_bits,
        mode_confusion,
        summarize,
    )
    from cbet_pipeline.evaluation.plots import plot_mode_confusion, plot_trajectories
    from cbet_pipeline.evaluation.render import GoalOverlayRenderer, GoalVideoRecorder, add_goal_markers
    from cbet_pipeline.evaluation.rollout import (
        EnvSlice,
        EnvSpec,
        PolicyProtocol,
        RolloutResult,
        RolloutWorkerError,
        run_rollouts,
    )


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_EXPORTS])


__all__ = [
    "CONFUSION_COLUMNS",
    "EnvSlice",
    "EnvSpec",
    "GoalOverlayRenderer",
    "GoalSet",
    "GoalVideoRecorder",
    "PolicyProtocol",
    "RolloutResult",
    "RolloutWorkerError",
    "achieved_modes",
    "add_goal_markers",
    "build_goal_set",
    "confusion_frame",
    "entropy_bits",
    "mode_confusion",
    "plot_mode_confusion",
    "plot_trajectories",
    "run_rollouts",
    "summarize",
]
