from kedro.pipeline import Node, Pipeline

from cbet_pipeline.pipelines.train.nodes import register_policy, train_policy, train_visual_policy

TRAIN_OUTPUTS = ["cbet_policy", "train_history", "train_loss_plot", "train_mlflow_metrics", "train_metrics"]


def create_pipeline(**kwargs) -> Pipeline:
    return Pipeline(
        [
            Node(
                train_policy,
                inputs=[
                    "dataset_description",
                    "play_tables",
                    "action_bins",
                    "cbet_checkpoint",
                    "params:train",
                ],
                outputs=TRAIN_OUTPUTS,
                name="train_cbet",
            ),
            Node(
                register_policy,
                inputs=["cbet_policy", "params:train"],
                outputs="cbet_model_registration",
                name="register_cbet",
            ),
        ]
    )


def create_visual_pipeline(**kwargs) -> Pipeline:
    """`train_visual`: C-BeT on the encode stage's camera features (goals: encoded future frames)."""
    return Pipeline(
        [
            Node(
                train_visual_policy,
                inputs=[
                    "dataset_description",
                    "play_tables",
                    "raw_recordings",
                    "step_features",
                    "step_feature_maps",
                    "visual_encoder",
                    "action_bins",
                    "visual_cbet_checkpoint",
                    "params:train",
                    "params:train_visual",
                ],
                outputs=[
                    "visual_cbet_policy",
                    "visual_train_history",
                    "visual_train_loss_plot",
                    "visual_train_mlflow_metrics",
                    "visual_train_metrics",
                ],
                name="train_visual_cbet",
            ),  # fmt: skip
            Node(
                register_policy,
                inputs=["visual_cbet_policy", "params:train_visual"],
                outputs="visual_cbet_model_registration",
                name="register_visual_cbet",
            ),
        ]
    )
