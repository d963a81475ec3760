"""The `evaluate` pipeline: goal sets chosen from the held-out and training episodes, then
goal-conditioned rollouts in the simulator; `evaluate_visual` the same for the visual policy."""

from kedro.pipeline import Node, Pipeline

from cbet_pipeline.pipelines.evaluate.nodes import (
    evaluate_config,
    evaluate_policy,
    evaluate_visual_policy,
    evaluate_visual_policy_in_scenes,
    select_goals,
)

# what both visual evaluations read first: the policy, the play and the encoded frames
VISUAL_POLICY_INPUTS = [
    "dataset_description",
    "visual_cbet_policy",
    "play_tables",
    "step_features",
    "step_feature_maps",
]
REPORTS = [
    "evaluation_rollouts",
    "evaluation_mode_confusion",
    "evaluation_trajectory_plot",
    "evaluation_confusion_plot",
]


def create_pipeline(**kwargs) -> Pipeline:
    return Pipeline(
        [
            Node(
                evaluate_config,
                inputs="params:evaluate",
                outputs="evaluate_config",
                name="parse_evaluate_config",
            ),
            Node(
                select_goals,
                inputs=["dataset_description", "cbet_policy", "play_tables", "evaluate_config"],
                outputs=["heldout_goal_set", "train_goal_set"],
                name="select_goals",
            ),
            Node(
                evaluate_policy,
                inputs=[
                    "dataset_description",
                    "cbet_policy",
                    "play_tables",
                    "heldout_goal_set",
                    "train_goal_set",
                    "evaluation_video_dir",
                    "evaluate_config",
                ],  # fmt: skip
                outputs=["evaluation_metrics", "evaluation_mlflow_metrics", *REPORTS, "evaluation_videos"],
                name="evaluate_cbet",
            ),
        ]
    )


def create_visual_pipeline(**kwargs) -> Pipeline:
    """`evaluate_visual`: the same rollouts and metric names for the visual policy."""
    return Pipeline(
        [
            Node(
                evaluate_config,
                inputs="params:evaluate_visual",
                outputs="evaluate_visual_config",
                name="parse_evaluate_visual_config",
            ),  # fmt: skip
            Node(
                select_goals,
                inputs=["dataset_description", "visual_cbet_policy", "play_tables", "evaluate_visual_config"],
                outputs=["visual_heldout_goal_set", "visual_train_goal_set"],
                name="select_visual_goals",
            ),
            Node(
                evaluate_visual_policy,
                inputs=[
                    *VISUAL_POLICY_INPUTS,
                    "visual_heldout_goal_set",
                    "visual_train_goal_set",
                    "visual_evaluation_video_dir",
                    "evaluate_visual_config",
                ],  # fmt: skip
                outputs=[
                    "visual_evaluation_metrics",
                    "visual_evaluation_mlflow_metrics",
                    *(f"visual_{name}" for name in REPORTS),
                    "visual_evaluation_videos",
                ],
                name="evaluate_visual_cbet",
            ),
        ]
    )


def create_visual_scenes_pipeline(**kwargs) -> Pipeline:
    """`evaluate_visual_scenes`: the visual policy on evaluate_visual's training goals again in
    each changed scene of `evaluate_visual_scenes.scene_variants` (the kitchen's distractors)."""
    return Pipeline(
        [
            Node(
                evaluate_config,
                inputs="params:evaluate_visual_scenes",
                outputs="evaluate_visual_scenes_config",
                name="parse_evaluate_visual_scenes_config",
            ),
            Node(
                evaluate_visual_policy_in_scenes,
                inputs=[
                    *VISUAL_POLICY_INPUTS,
                    "visual_train_goal_set",
                    "visual_scenes_video_dir",
                    "evaluate_visual_scenes_config",
                ],  # fmt: skip
                outputs=[
                    "visual_scenes_metrics",
                    "visual_scenes_mlflow_metrics",
                    "visual_scenes_rollouts",
                    "visual_scenes_tables",
                    "visual_scenes_videos",
                ],
                name="evaluate_visual_cbet_in_scenes",
            ),
        ]
    )
