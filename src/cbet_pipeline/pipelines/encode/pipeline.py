from kedro.pipeline import Node, Pipeline

from cbet_pipeline.pipelines.encode.nodes import diagnose, embed_all_steps, fit_encoders


def create_pipeline(**kwargs) -> Pipeline:
    return Pipeline(
        [
            Node(
                fit_encoders,
                inputs=["dataset_description", "play_tables", "raw_recordings", "params:encode"],
                outputs=["visual_encoder", "byol_history", "byol_loss_plot", "byol_fit_metrics"],
                name="fit_camera_encoders",
            ),
            Node(
                embed_all_steps,
                inputs=["play_tables", "raw_recordings", "visual_encoder", "byol_fit_metrics"],
                outputs=["step_features", "step_feature_maps", "byol_encode_metrics"],
                name="embed_frames",
            ),
            Node(
                diagnose,
                inputs=[
                    "dataset_description",
                    "step_features",
                    "step_feature_maps",
                    "play_tables",
                    "byol_encode_metrics",
                    "params:encode",
                ],
                outputs=["encode_metrics", "encode_mlflow_metrics", "representation_diagnostic_plot"],
                name="representation_diagnostic",
            ),
        ]
    )
