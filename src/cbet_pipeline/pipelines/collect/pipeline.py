from kedro.pipeline import Node, Pipeline

from cbet_pipeline.pipelines.collect.nodes import collect_play_data


def create_pipeline(**kwargs) -> Pipeline:
    return Pipeline(
        [
            Node(
                collect_play_data,
                inputs=["dataset_description", "params:collect"],
                outputs=["raw_recordings", "collect_mlflow_metrics", "collect_metrics"],
                name="collect_play_data",
            )
        ]
    )
