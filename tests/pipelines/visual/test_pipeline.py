"""The visual chain's pipelines (encode -> train_visual -> evaluate_visual) in memory, on the toy
world filmed from above: BYOL encoders on its frames, a keypoint C-BeT on their feature maps,
rollouts that render and encode the camera at every step."""

import mlflow
import numpy as np
import pytest

from cbet_pipeline.encoders.features import FeatureMaps, VisualEncoder
from cbet_pipeline.pipelines import bins, collect, encode, ingest
from cbet_pipeline.pipelines.evaluate.pipeline import create_visual_pipeline as create_evaluate_visual
from cbet_pipeline.pipelines.train.pipeline import create_visual_pipeline as create_train_visual
from cbet_pipeline.policy import VisualPolicy
from tests.pipelines.conftest import run_in_memory
from tests.toy_dataset import TOY_CAMERA, toy_parameters

# its module fixture runs collect, ingest and encode in-process (about 15 s alone)
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def chain(work):
    params = toy_parameters("toy_camera")
    data = run_in_memory(
        collect.create_pipeline(), {"dataset_description": TOY_CAMERA, "params:collect": params["collect"]}
    )
    data |= run_in_memory(ingest.create_pipeline(), {"dataset_description": TOY_CAMERA, "params:ingest": params["ingest"],
                                                     "raw_recordings": data["raw_recordings"]})  # fmt: skip
    data |= run_in_memory(
        bins.create_pipeline(), {"play_tables": data["play_tables"], "params:bins": params["bins"]}
    )
    common = {
        "dataset_description": TOY_CAMERA,
        "play_tables": data["play_tables"],
        "raw_recordings": data["raw_recordings"],
    }
    data |= run_in_memory(encode.create_pipeline(), {**common, "params:encode": params["encode"]})
    with mlflow.start_run(run_name="train_visual"):
        data |= run_in_memory(create_train_visual(), {
            **common, "step_features": data["step_features"], "step_feature_maps": data["step_feature_maps"],
            "visual_encoder": data["visual_encoder"], "action_bins": data["action_bins"],
            "visual_cbet_checkpoint": work / "visual" / "checkpoint.pt", "params:train": params["train"],
            "params:train_visual": {**params["train_visual"], "registered_model_name": "cbet-toy-camera-tiny"},
        })  # fmt: skip
    data |= run_in_memory(create_evaluate_visual(), {
        "dataset_description": TOY_CAMERA, "visual_cbet_policy": data["visual_cbet_policy"],
        "play_tables": data["play_tables"], "step_features": data["step_features"],
        "step_feature_maps": data["step_feature_maps"], "visual_evaluation_video_dir": work / "visual" / "videos",
        "params:evaluate_visual": params["evaluate_visual"],
    })  # fmt: skip
    return data


def test_encode_fits_an_encoder_per_camera_and_encodes_every_frame(chain):
    assert isinstance(chain["visual_encoder"], VisualEncoder) and chain["visual_encoder"].cameras == ("top",)
    assert chain["step_features"].num_rows == chain["play_tables"].steps.num_rows
    assert isinstance(chain["step_feature_maps"], FeatureMaps) and "top" in chain["step_feature_maps"].maps
    assert any(k.startswith("diagnostic.top.") for k in chain["encode_metrics"])


def test_train_visual_and_evaluate_visual_score_on_the_toys_scale(chain):
    policy = chain["visual_cbet_policy"]
    assert isinstance(policy, VisualPolicy) and policy.reads_maps and policy.cameras == ("top",)
    assert np.isfinite(chain["visual_train_history"][-1]["validation_loss"])
    metrics = chain["visual_evaluation_metrics"]
    assert 0 <= metrics["heldout_goal_score"] <= TOY_CAMERA.max_score
    assert metrics["heldout_goal_fraction"] == pytest.approx(
        metrics["heldout_goal_score"] / TOY_CAMERA.max_score
    )
