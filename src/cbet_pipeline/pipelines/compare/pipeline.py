from kedro.pipeline import Node, Pipeline

from cbet_pipeline.pipelines.compare.nodes import build_comparison_goals, method_node, summarize_comparison

# The methods of the comparison; each has a block in conf/base/parameters_compare.yml.
METHODS = ("cbet", "cbet_unimodal", "bet", "gcbc", "cbet_labels")


def create_goals_pipeline() -> Pipeline:
    return Pipeline([Node(build_comparison_goals, inputs=["dataset_description", "play_tables", "params:compare"],
                          outputs="compare_goal_sets", name="compare_goal_sets")])  # fmt: skip


def create_method_pipeline(method: str) -> Pipeline:
    return Pipeline([
        Node(
            method_node(method),
            inputs=["dataset_description", "play_tables", "action_bins", "compare_goal_sets", f"compare_{method}_dir",
                    "params:train", "params:compare"],
            outputs=f"compare_{method}_results",
            name=f"compare_{method}",
        )
    ])  # fmt: skip


def create_summary_pipeline() -> Pipeline:
    return Pipeline([
        Node(
            summarize_comparison,
            inputs=["dataset_description", "params:compare", *[f"compare_{m}_results" for m in METHODS]],
            outputs=["compare_table", "compare_table_markdown", "compare_chart", "compare_metrics",
                     "compare_mlflow_metrics"],
            name="compare_summary",
        )
    ])  # fmt: skip


def create_pipeline(**kwargs) -> Pipeline:
    pipeline = create_goals_pipeline()
    for method in METHODS:
        pipeline += create_method_pipeline(method)
    return pipeline + create_summary_pipeline()
