from kedro.pipeline import Node, Pipeline

from cbet_pipeline.pipelines.export.nodes import tables_for_export


def create_pipeline(**kwargs) -> Pipeline:
    return Pipeline(
        [
            Node(
                tables_for_export,
                inputs=["dataset_description", "play_tables", "raw_recordings"],
                outputs=["minari_export", "lerobot_export"],
                name="export_play_tables",
            )
        ]
    )
