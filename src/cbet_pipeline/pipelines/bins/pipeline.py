from kedro.pipeline import Node, Pipeline

from cbet_pipeline.pipelines.bins.nodes import fit_bins


def create_pipeline(**kwargs) -> Pipeline:
    return Pipeline(
        [
            Node(
                fit_bins,
                inputs=["play_tables", "params:bins"],
                outputs=["action_bins", "action_bins_artifact", "action_bins_plot", "bins_mlflow_metrics"],
                name="fit_action_bins",
            )
        ]
    )
