"""The dataset description: its checks, the registry, and the toy dataset's rules."""

import pickle

import numpy as np
import pytest

from cbet_pipeline.envs.registry import DATASETS, dataset_description, register_dataset
from cbet_pipeline.envs.task import DatasetDescription
from tests.toy_dataset import TOY, TOY_OFFLINE, collect, goal_scores, outcomes

BLOCKPUSH = dataset_description("blockpush")


def test_recordings_of_another_size_are_refused_with_the_folder_named():
    BLOCKPUSH.check_recorded(16, 2, "data/01_raw/blockpush")
    with pytest.raises(ValueError, match=r"data/01_raw/blockpush: recorded states have 4 dims and actions 3"):
        BLOCKPUSH.check_recorded(4, 3, "data/01_raw/blockpush")


def test_registry_names_the_known_datasets_and_refuses_a_second_of_a_name():
    with pytest.raises(KeyError, match="known datasets: .*blockpush"):
        dataset_description("kitchen_typo")
    impostor = DatasetDescription(**{**TOY.__dict__, "name": "blockpush"})
    with pytest.raises(ValueError, match="already registered"):
        register_dataset(impostor)
    assert DATASETS["blockpush"] is BLOCKPUSH


def test_description_rejects_dimensions_outside_the_state_and_bad_names():
    with pytest.raises(ValueError, match="goal_dims"):
        DatasetDescription(**{**TOY.__dict__, "goal_dims": (7,)})
    with pytest.raises(ValueError, match="identifier"):
        DatasetDescription(**{**TOY.__dict__, "name": "toy-data"})
    with pytest.raises(ValueError, match="no simulator"):
        TOY_OFFLINE.require_simulator()


def test_toy_rules_score_out_of_two_and_its_collector_records_the_raw_format(tmp_path):
    states = np.array([[0.8, 0.8, 0.0, 1.0], [0.0, 0.0, 0.0, 0.0]], np.float32)
    achieved = outcomes(states)
    np.testing.assert_array_equal(achieved, [[0, 1], [-1, 0]])
    np.testing.assert_array_equal(goal_scores(achieved, np.array([[0, 1], [1, 1]])), [2.0, 0.0])
    assert (TOY.modes_of(states[None]) == -1).all()  # no play modes
    result = collect(tmp_path, {"num_episodes": 2, "max_steps": 40, "seed": 1})
    assert result.metrics()["episodes"] == 2 and len(list(tmp_path.glob("episode_*"))) == 2


def test_every_registered_description_pickles():
    """A comparison's parallel seeds receive the description in spawned workers by pickle
    (the visual kitchen's goal kinds were closures once, and its comparison failed there)."""
    for name, description in DATASETS.items():
        restored = pickle.loads(pickle.dumps(description))
        assert restored.name == name and [k.name for k in restored.goal_kinds] == [
            k.name for k in description.goal_kinds
        ]
