"""The one training recipe: read strictly, and the visual chain and compared methods as overrides."""

import pytest
import yaml

from cbet_pipeline.comparison import MethodSpec
from cbet_pipeline.fitting import TrainingRecipe, training_recipe, visual_training_recipe
from tests.conftest import PROJECT_ROOT


def _params(stage: str) -> dict:
    return yaml.safe_load((PROJECT_ROOT / f"conf/base/parameters_{stage}.yml").read_text())["blockpush"][stage]


def test_unknown_keys_are_refused_wherever_they_are():
    recipe = training_recipe(_params("train"))
    assert recipe.model["window"] == 5 and recipe.train_config().epochs == 100
    with pytest.raises(ValueError, match=r"unknown training recipe parameters \['epochs'\]"):
        TrainingRecipe.from_params({"epochs": 3})
    with pytest.raises(ValueError, match=r"unknown cbet model parameters \['windw'\]"):
        recipe.overridden({"model": {"windw": 3}})
    with pytest.raises(ValueError, match=r"unknown optimization parameters \['learning_rate'\]"):
        recipe.overridden({"optimization": {"learning_rate": 1.0}})
    with pytest.raises(ValueError, match="goal_rule"):
        recipe.overridden({"goal_rule": "last"})


def test_overrides_merge_within_an_architecture_family_and_replace_across():
    recipe = training_recipe(_params("train"))
    keypoints = recipe.overridden({"architecture": "keypoint_cbet", "model": {"keypoints": 8}})
    assert keypoints.model["n_embd"] == recipe.model["n_embd"] and keypoints.model["keypoints"] == 8
    gcbc = recipe.overridden({"architecture": "gcbc", "model": {"hidden": 64}})
    assert gcbc.model == {"hidden": 64}  # C-BeT's fields mean nothing to an MLP
    assert gcbc.optimization == recipe.optimization


def test_visual_chain_and_methods_are_the_train_recipe_with_their_overrides():
    recipe = training_recipe(_params("train"))
    visual = visual_training_recipe(_params("train"), _params("train_visual"))
    assert visual.model == {**recipe.model, "obs_keep": None, "goal_keep": None, "input_noise": 0.0}
    assert visual.train_config().epochs == 80 and visual.train_config().lr == recipe.train_config().lr
    compare = _params("compare")
    specs = {m: MethodSpec.from_params(m, block, recipe, compare["common"]) for m, block in compare["methods"].items()}
    assert specs["cbet"].model == recipe.model and specs["cbet"].train_config(2).epochs == 35
    assert specs["bet"].model == {**recipe.model, "conditioning": "none"}
    assert specs["gcbc"].train_config(0).batch_size == 256 and specs["gcbc"].goal_rule == "random_future"
    assert "optimization.seed" not in specs["cbet"].params()  # each run's seed is its own param
