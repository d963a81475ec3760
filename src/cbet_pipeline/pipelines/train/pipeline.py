from kedro.pipeline import Node, Pipeline

from cbet_pipeline.pipelines.train.nodes import register_policy, train_policy


def create_pipeline(**kwargs) -> Pipeline:
    return Pipeline(
        [
            Node(
                train_policy,
                inputs=["steps", "episodes", "action_bins", "cbet_checkpoint", "params:train"],
                outputs=["cbet_policy", "train_history", "train_loss_plot", "train_mlflow_metrics"],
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
