from kedro.pipeline import Node, Pipeline

from cbet_pipeline.pipelines.compare.nodes import (
    build_comparison_goals,
    method_node,
    summarize_comparison,
    summarize_visual_comparison,
    visual_method_node,
)

# The methods of the comparison; each has a block in conf/base/parameters_compare.yml.
METHODS = ("cbet", "cbet_unimodal", "bet", "gcbc", "wgcsl", "gofar", "cibc", "gti", "ril", "play_lmp",
           "cbet_labels")  # fmt: skip
# The methods of the comparison on camera features (parameters_compare_visual.yml): the goal-reaching
# baselines' rewards compare states' achieved goals, which camera features do not carry.
VISUAL_METHODS = ("cbet", "cbet_unimodal", "bet", "gcbc", "cbet_labels")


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


# ------------------------------------------------ the same methods on the encode stage's camera features
def create_visual_goals_pipeline() -> Pipeline:
    return Pipeline([Node(build_comparison_goals, inputs=["dataset_description", "play_tables", "params:compare_visual"],
                          outputs="compare_visual_goal_sets", name="compare_visual_goal_sets")])  # fmt: skip


def create_visual_method_pipeline(method: str) -> Pipeline:
    return Pipeline([
        Node(
            visual_method_node(method),
            inputs=["dataset_description", "play_tables", "action_bins", "step_features", "visual_encoder",
                    "compare_visual_goal_sets", f"compare_visual_{method}_dir", "params:train", "params:train_visual",
                    "params:compare_visual"],
            outputs=f"compare_visual_{method}_results",
            name=f"compare_visual_{method}",
        )
    ])  # fmt: skip


def create_visual_summary_pipeline() -> Pipeline:
    return Pipeline([
        Node(
            summarize_visual_comparison,
            inputs=["dataset_description", "params:compare_visual", "compare_visual_goal_sets",
                    *[f"compare_visual_{m}_results" for m in VISUAL_METHODS]],
            outputs=["compare_visual_table", "compare_visual_table_markdown", "compare_visual_chart",
                     "compare_visual_metrics", "compare_visual_mlflow_metrics"],
            name="compare_visual_summary",
        )
    ])  # fmt: skip


def create_pipeline(**kwargs) -> Pipeline:
    pipeline = create_goals_pipeline()
    for method in METHODS:
        pipeline += create_method_pipeline(method)
    return pipeline + create_summary_pipeline()
