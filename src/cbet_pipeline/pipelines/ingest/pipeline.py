from kedro.pipeline import Node, Pipeline

from cbet_pipeline.pipelines.ingest.nodes import ingest_play_data, plot_play_data


def create_pipeline(**kwargs) -> Pipeline:
    return Pipeline(
        [
            Node(
                ingest_play_data,
                inputs=["dataset_description", "raw_recordings", "params:ingest"],
                outputs=["play_tables", "ingest_mlflow_metrics", "ingest_metrics"],
                name="ingest_play_data",
            ),
            Node(
                plot_play_data,
                inputs=["dataset_description", "play_tables"],
                outputs="play_data_plot",
                name="plot_play_data",
            ),
        ]
    )
