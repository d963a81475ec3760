from kedro.pipeline import Node, Pipeline

from cbet_pipeline.pipelines.evaluate.nodes import evaluate_policy


def create_pipeline(**kwargs) -> Pipeline:
    return Pipeline(
        [
            Node(
                evaluate_policy,
                inputs=["cbet_policy", "steps", "episodes", "evaluation_video_dir", "params:evaluate"],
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
