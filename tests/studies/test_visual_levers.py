"""The visual-lever study's pieces that need no training: its levers and the evaluation it cuts."""

import argparse
import json

import pytest

from studies.training_schedule import input_folders
from studies.visual_levers import INPUTS, STARTS, encoder_agreement, lever_params, parse_lever

pytestmark = pytest.mark.slow  # the studies' own pieces (studies/), not the library's


def test_a_lever_keeps_its_params_and_evaluates_the_heldout_goals_alone_unless_full(tmp_path):
    name, params = parse_lever("repeat32=kitchen_visual.train_visual.proprio_repeat=32")
    assert (name, params) == ("repeat32", "kitchen_visual.train_visual.proprio_repeat=32")
    cut = lever_params("kitchen_visual", params, full=False).split(",")
    assert cut[0] == params and "kitchen_visual.evaluate_visual.train_reference=false" in cut
    assert lever_params("kitchen_visual", params, full=True) == params
    assert parse_lever("base=") == ("base", "") and lever_params("fork", "", full=True) == ""
    with pytest.raises(argparse.ArgumentTypeError, match="name=params"):
        parse_lever("no equals sign")
    with pytest.raises(FileNotFoundError, match="run `dvc repro train_visual@kitchen_visual`"):
        input_folders(tmp_path, "kitchen_visual", INPUTS, "train_visual")
    # a recording lever runs every stage in its copy: it needs nothing of the root's data
    assert STARTS["collect"][0].startswith("collect,ingest,encode,bins,")
    assert input_folders(tmp_path, "kitchen_visual", STARTS["collect"][1], "train_visual") == []
    metrics = {"diagnostic.all_cameras.nn_kettle_agreement": 0.99, "diagnostic.front_left.nn_kettle_agreement": 0.9,
               "diagnostic.all_cameras.random_kettle_agreement": 0.6, "front_left.byol_final_loss": 2.0}  # fmt: skip
    (tmp_path / "encode_metrics.json").write_text(json.dumps(metrics))
    assert encoder_agreement(tmp_path / "encode_metrics.json") == {"nn_kettle_agreement": 0.99}
