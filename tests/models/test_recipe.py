"""The one training recipe: read strictly, and the visual chain and compared methods as overrides."""

import pytest
import yaml

from cbet_pipeline.comparison import MethodSpec
from cbet_pipeline.envs.registry import dataset_description
from cbet_pipeline.fitting import TrainingRecipe
from cbet_pipeline.pipeline_registry import register_pipelines
from cbet_pipeline.pipelines.parameter_checks import ParameterError, check_pipeline_parameters
from cbet_pipeline.pipelines.train.config import TrainStageConfig, VisualTrainStageConfig
from tests.conftest import PROJECT_ROOT


def _params(stage: str, dataset: str = "blockpush") -> dict:
    return yaml.safe_load((PROJECT_ROOT / f"conf/base/parameters_{stage}.yml").read_text())[dataset][stage]


def test_unknown_keys_are_refused_wherever_they_are():
    recipe = TrainStageConfig.from_params(_params("train")).recipe
    assert recipe.model["window"] == 5 and recipe.train_config().epochs == 35
    with pytest.raises(ValueError, match=r"unknown training recipe parameters \['epochs'\]"):
        TrainingRecipe.from_params({"epochs": 3})
    with pytest.raises(ValueError, match=r"unknown cbet model parameters \['windw'\]"):
        recipe.overridden({"model": {"windw": 3}})
    with pytest.raises(ValueError, match=r"unknown optimization parameters \['learning_rate'\]"):
        recipe.overridden({"optimization": {"learning_rate": 1.0}})
    with pytest.raises(ValueError, match="goal_rule"):
        recipe.overridden({"goal_rule": "last"})


def test_overrides_merge_within_an_architecture_family_and_replace_across():
    recipe = TrainStageConfig.from_params(_params("train")).recipe
    keypoints = recipe.overridden({"architecture": "keypoint_cbet", "model": {"keypoints": 8}})
    assert keypoints.model["n_embd"] == recipe.model["n_embd"] and keypoints.model["keypoints"] == 8
    gcbc = recipe.overridden({"architecture": "gcbc", "model": {"hidden": 64}})
    assert gcbc.model == {"hidden": 64}  # C-BeT's fields mean nothing to an MLP
    assert gcbc.optimization == recipe.optimization


def test_visual_chain_and_methods_are_the_train_recipe_with_their_overrides():
    recipe = TrainStageConfig.from_params(_params("train")).recipe
    visual = VisualTrainStageConfig.from_params(_params("train"), _params("train_visual")).recipe
    assert visual.model == {**recipe.model, "obs_keep": None, "goal_keep": None, "input_noise": 0.0}
    # the visual recipe keeps its own schedule; what it does not set comes from the train recipe
    assert visual.train_config().epochs == 80 != recipe.train_config().epochs
    assert visual.train_config().batch_size == recipe.train_config().batch_size
    assert visual.train_config().num_threads == 2 != recipe.train_config().num_threads
    compare = _params("compare")
    specs = {
        m: MethodSpec.from_params(m, block, recipe, compare["common"])
        for m, block in compare["methods"].items()
    }
    assert specs["cbet"].model == recipe.model and specs["cbet"].train_config(2).epochs == 35
    assert specs["bet"].model == {**recipe.model, "conditioning": "none"}
    assert specs["gcbc"].train_config(0).batch_size == 256 and specs["gcbc"].goal_rule == "random_future"
    assert "optimization.seed" not in specs["cbet"].params()  # each run's seed is its own param


@pytest.mark.parametrize(
    "block, changes, problem",
    [
        ("train", {"optimization": {"epochs": -1}}, "TrainConfig.epochs must be at least 1, got -1"),
        ("train", {"optimization": {"epochs": "abc"}}, "TrainConfig.epochs = 'abc': expected an integer"),
        ("train", {"optimization": {"epochs": 1.5}}, "TrainConfig.epochs = 1.5: expected an integer"),
        ("train", {"optimization": {"lr": float("nan")}}, "TrainConfig.lr = nan: expected a finite number"),
        ("train", {"optimization": {"batch_size": 0}}, "TrainConfig.batch_size must be at least 1"),
        ("train", {"optimization": {"num_threads": 0}}, "TrainConfig.num_threads must be at least 1"),
        ("train", {"model": {"window": "5"}}, "CBeTConfig.window = '5': expected an integer"),
        ("bins", {"k": -1}, "BinsConfig.k must be at least 1, got -1"),
        (
            "ingest",
            {"validation_fraction": 1.5},
            "IngestConfig.validation_fraction must lie in [0, 1), got 1.5",
        ),
        ("ingest", {"validation_fraction": -0.5}, "IngestConfig.validation_fraction must lie in [0, 1)"),
        (
            "ingest",
            {"steps_row_group_size": 1024},
            "unknown IngestConfig parameters ['steps_row_group_size']",
        ),
    ],
    ids=[
        "epochs-negative",
        "epochs-text",
        "epochs-fraction",
        "lr-nan",
        "batch-0",
        "threads-0",
        "window-text",
        "k-negative",
        "validation-above-1",
        "validation-negative",
        "ignored-key",
    ],
)
def test_nonsense_parameters_fail_the_pipeline_before_its_first_node(block, changes, problem):
    """What `kedro run` checks before any node (ParameterCheckHooks): the block is named, and
    nothing is loaded from the catalog but parameters."""
    params = {s: _params(s) for s in ("ingest", "bins", "train", "train_visual", "evaluate")}
    pipelines = register_pipelines()
    chain = (pipelines["ingest"] + pipelines["bins"] + pipelines["train"]).only_nodes_with_namespaces(
        ["blockpush"]
    )

    def load(name: str):
        assert name.startswith("params:blockpush."), name
        return params[name.removeprefix("params:blockpush.")]

    check_pipeline_parameters(chain, load)  # the project's own parameters pass
    params[block] = {**params[block], **{k: {**params[block].get(k, {}), **v} if isinstance(v, dict) else v
                                         for k, v in changes.items()}}  # fmt: skip
    with pytest.raises(ParameterError) as err:
        check_pipeline_parameters(chain, load)
    assert f"parameters blockpush.{block}:" in str(err.value) and problem in str(err.value), str(err.value)


def test_proprio_latest_only_shows_the_proprio_numbers_at_the_last_step_only():
    from torch import nn

    from cbet_pipeline.encoders.features import EMBEDDING_DIM, VisualEncoder, VisualObservationConfig

    observation = VisualObservationConfig(cameras=("front",), proprio_indices=(0, 2), proprio_repeat=1)
    encoder = VisualEncoder({"front": nn.Identity()}, {}, observation)
    own = {"proprio_latest_only": True, "proprio_repeat": 3}
    config = VisualTrainStageConfig.from_params(_params("train"), {**_params("train_visual"), **own})
    weighted, recipe = config.for_encoder(encoder)
    # two angles as (sin, cos), three copies each, after the one camera's embedding
    assert weighted.obs_dim == EMBEDDING_DIM + 12
    assert recipe.model["latest_only"] == list(range(EMBEDDING_DIM, EMBEDDING_DIM + 12))
    # without the flag the recipe is the stage's own; camera only has no proprio to show last
    assert VisualTrainStageConfig.from_params(_params("train"), _params("train_visual")).for_encoder(encoder)[
        1
    ].model.get("latest_only") in (None, [])
    with pytest.raises(ValueError, match="needs proprio beside the embeddings"):
        VisualTrainStageConfig.from_params(
            _params("train"), {**_params("train_visual"), "proprio_latest_only": True, "proprio_repeat": 0}
        ).for_encoder(encoder)
    with pytest.raises(ValueError, match="proprio_latest_only: expected true or false, got 'yes'"):
        VisualTrainStageConfig.from_params(
            _params("train"), {**_params("train_visual"), "proprio_latest_only": "yes"}
        )


def test_goal_keep_outcome_keeps_the_datasets_outcome_dims_only():
    recipe = TrainStageConfig.from_params(_params("train")).recipe.overridden(
        {"model": {"goal_keep": "outcome"}}
    )
    kitchen = recipe.for_dataset(dataset_description("kitchen"))
    assert kitchen.model["goal_keep"] == list(range(9, 30))  # the objects' joints, never the arm's
    assert recipe.for_dataset(dataset_description("blockpush")).model["goal_keep"] == [0, 1, 3, 4]
    assert kitchen.for_dataset(dataset_description("kitchen")) == kitchen  # resolved once
    whole = recipe.overridden({"model": {"goal_keep": "observation", "obs_keep": [0, 2, 5]}})
    assert whole.for_dataset(dataset_description("kitchen")).model["goal_keep"] == [0, 2, 5]
    with pytest.raises(ValueError, match="goal_keep names one of"):
        recipe.overridden({"model": {"goal_keep": "arm"}})


def test_kitchen_job_asks_by_outcome_while_its_comparison_keeps_the_papers_whole_frame():
    kitchen = dataset_description("kitchen")
    job = TrainStageConfig.from_params(_params("train", "kitchen")).recipe.for_dataset(kitchen)
    assert job.model["goal_keep"] == list(range(9, 30))
    compare = _params("compare", "kitchen")
    specs = {
        m: MethodSpec.from_params(m, compare["methods"][m], job, compare["common"]).for_dataset(kitchen)
        for m in ("cbet", "cbet_unimodal", "gcbc")
    }
    assert specs["cbet"].model["goal_keep"] == specs["cbet_unimodal"].model["goal_keep"] == list(range(30))
    assert specs["cbet"].model["n_layer"] == job.model["n_layer"]  # common.model merges, not replaces
    # gcbc is another architecture: its model is its own block, C-BeT's keys dropped
    assert specs["gcbc"].architecture == "gcbc" and "n_head" not in specs["gcbc"].model
