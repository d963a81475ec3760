"""Goal-conditioned evaluation: goal sets from recorded episodes, batched rollouts, metrics, plots.

The simulator side (environments, their worker pool, goal videos) lives in `envs`; this
package scores what a policy does there with the rules of the dataset's description.
"""

from cbet_pipeline.envs.pool import EnvPool, EnvSpec, RolloutWorkerError
from cbet_pipeline.evaluation.goals import GoalSet, build_goal_set
from cbet_pipeline.evaluation.metrics import (
    confusion_columns,
    confusion_frame,
    entropy_bits,
    mode_confusion,
    summarize,
)
from cbet_pipeline.evaluation.plots import plot_mode_confusion, plot_trajectories
from cbet_pipeline.evaluation.rollout import RolloutPolicy, RolloutResult, run_rollouts

__all__ = [
    "EnvPool",
    "EnvSpec",
    "GoalSet",
    "RolloutPolicy",
    "RolloutResult",
    "RolloutWorkerError",
    "build_goal_set",
    "confusion_columns",
    "confusion_frame",
    "entropy_bits",
    "mode_confusion",
    "plot_mode_confusion",
    "plot_trajectories",
    "run_rollouts",
    "summarize",
]
