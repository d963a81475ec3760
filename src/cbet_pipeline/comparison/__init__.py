"""The paper's comparison (Table 3 and the labels ablation) as library calls, in four parts:
running (`methods`), statistics (`statistics`), the chart (`plots`), its MLflow runs (`runs`), and
a method or the summary as the stages run them (`stage`).

Every method trains on the same tables and bins and is evaluated on the same saved goal
sets, once per seed. Each (method, seed) is one MLflow child run under one parent run for
the comparison; the summary table is rebuilt from the child runs' metrics, so what the
table says is what MLflow holds.

    spec = MethodSpec.from_params("cbet", params["methods"]["cbet"], TrainStageConfig.from_params(train_params).recipe,
                              params["common"])
    record = run_method_seed(task, spec, seed, steps, episodes, bin_centers, goal_sets, evaluate_config)
    table = summary_table(records, ["cbet"])   # method, mean held-out score, 95% CI, ...

A comparison is resumable: its id leaves out which seeds run, and a (method, seed) whose latest
child run has the method's settings is reused (`reusable_records`), not trained again.
"""

from cbet_pipeline.comparison.methods import MethodSpec, SeedRecord, run_method_seed, run_seeds
from cbet_pipeline.comparison.plots import plot_comparison
from cbet_pipeline.comparison.runs import (
    METHOD_TAG,
    PARENT_TAG,
    SEED_TAG,
    log_seed_run,
    parent_run,
    records_from_child_runs,
    reusable_records,
)
from cbet_pipeline.comparison.stage import VISUAL_PREFIX, comparison_key, kind_trials, run_method, summarize
from cbet_pipeline.comparison.statistics import (
    SUMMARY_METRICS,
    comparison_id,
    mean_ci95,
    summary_table,
    table_markdown,
)

__all__ = [
    "METHOD_TAG",
    "PARENT_TAG",
    "SEED_TAG",
    "VISUAL_PREFIX",
    "SUMMARY_METRICS",
    "MethodSpec",
    "SeedRecord",
    "comparison_id",
    "comparison_key",
    "kind_trials",
    "log_seed_run",
    "mean_ci95",
    "parent_run",
    "plot_comparison",
    "records_from_child_runs",
    "reusable_records",
    "run_method",
    "run_method_seed",
    "run_seeds",
    "summarize",
    "summary_table",
    "table_markdown",
]
