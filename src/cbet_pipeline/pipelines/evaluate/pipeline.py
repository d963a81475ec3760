from kedro.pipeline import Node, Pipeline

from cbet_pipeline.pipelines.evaluate.nodes import evaluate_policy, evaluate_visual_policy


def create_pipeline(**kwargs) -> Pipeline:
    return Pipeline(
        [
            Node(
                evaluate_policy,
                inputs=["dataset_description", "cbet_policy", "play_tables", "evaluation_video_dir", "params:evaluate"],
                outputs=[
                    "evaluation_metrics",
                    "evaluation_mlflow_metrics",
                    "heldout_goal_set",
                    "train_goal_set",
                    "evaluation_rollouts",
                    "evaluation_mode_confusion",
                    "evaluation_trajectory_plot",
                    "evaluation_confusion_plot",
                ],
                name="evaluate_cbet",
            )
        ]
    )


def create_visual_pipeline(**kwargs) -> Pipeline:
    """`evaluate_visual`: the same rollouts and metric names for the visual policy."""
    return Pipeline(
        [
            Node(
                evaluate_visual_policy,
                inputs=[
                    "dataset_description",
                    "visual_cbet_policy",
                    "play_tables",
                    "step_features",
                    "step_feature_maps",
                    "visual_evaluation_video_dir",
                    "params:evaluate_visual",
                ],
                outputs=[
                    "visual_evaluation_metrics",
                    "visual_evaluation_mlflow_metrics",
                    "visual_heldout_goal_set",
                    "visual_train_goal_set",
                    "visual_evaluation_rollouts",
                    "visual_evaluation_mode_confusion",
                    "visual_evaluation_trajectory_plot",
                    "visual_evaluation_confusion_plot",
                ],
                name="evaluate_visual_cbet",
            )  # fmt: skip
        ]
    )
