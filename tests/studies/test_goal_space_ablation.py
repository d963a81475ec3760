"""The goal-space ablation changes only what it says: the full variant's goal input (and the
goal-reaching methods' achieved goal) are the observed state dims, with the reward's threshold
kept; the compact one is the comparison's method as it runs."""

from __future__ import annotations

import pytest
import yaml

from cbet_pipeline.comparison.methods import MethodSpec
from cbet_pipeline.envs.registry import dataset_description
from cbet_pipeline.pipelines.train.config import TrainStageConfig
from studies.goal_space_ablation import method_in_goal_space
from tests.toy_dataset import PROJECT_ROOT


@pytest.mark.parametrize("method", ["wgcsl", "gofar", "ril"])
def test_full_goal_space_reads_every_observed_dim(method):
    load = lambda name: yaml.safe_load((PROJECT_ROOT / f"conf/base/{name}").read_text())["blockpush"]  # noqa: E731
    compare, train = load("parameters_compare.yml")["compare"], load("parameters_train.yml")["train"]
    recipe = TrainStageConfig.from_params(train).recipe
    spec = MethodSpec.from_params(method, compare["methods"][method], recipe, compare["common"])
    spec = spec.for_dataset(dataset_description("blockpush"))
    assert method_in_goal_space(spec, "compact") is spec
    full = method_in_goal_space(spec, "full").recipe
    observed = compare["methods"][method]["model"]["obs_keep"]
    assert full.model["goal_keep"] == observed
    if method != "ril":  # the goal-reaching ones' reward reads the same dims; the threshold stays
        assert full.model["achieved_goal"] == observed
        assert full.model["goal_threshold"] == spec.recipe.model["goal_threshold"]
    assert {k: v for k, v in full.model.items() if k not in ("achieved_goal", "goal_keep")} == {
        k: v for k, v in spec.recipe.model.items() if k not in ("achieved_goal", "goal_keep")
    }
