from kedro.pipeline import Node, Pipeline

from cbet_pipeline.pipelines.ingest.nodes import ingest_play_data, plot_play_data


def create_pipeline(**kwargs) -> Pipeline:
    return Pipeline(
        [
            Node(
                ingest_play_data,
                inputs=["raw_recordings", "params:ingest"],
                outputs=["steps", "episodes", "ingest_report", "ingest_mlflow_metrics", "ingest_metrics"],
                name="ingest_play_data",
            ),
            Node(
                plot_play_data,
                inputs=["steps", "episodes"],
                outputs="play_data_plot",
                name="plot_play_data",
            ),
        ]
    )
