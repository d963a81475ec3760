import json

import numpy as np
import pytest
from mlflow.tracking import MlflowClient

from cbet_pipeline.policy import Policy

pytestmark = pytest.mark.slow  # its fixture trains a policy in-process (about 12 s alone)


def test_train_fits_a_policy_and_registers_it(trained, params, work):
    policy = trained["cbet_policy"]
    assert isinstance(policy, Policy) and (policy.obs_dim, policy.model.config.action_dim) == (4, 3)
    history = trained["train_history"]
    assert len(history) == params["train"]["optimization"]["epochs"]
    assert np.isfinite(history[-1]["validation_loss"]) and np.isfinite(history[-1]["validation_action_error"])
    assert trained["cbet_model_registration"].registered_model_name == "cbet-toy-tiny"
    record = json.loads((work / "cbet_model_registration.json").read_text())  # the catalog dataset saved it
    versions = MlflowClient().get_registered_model("cbet-toy-tiny").latest_versions
    assert versions and record == {"model_uri": f"models:/cbet-toy-tiny/{versions[-1].version}",
                                   "registered_model_name": "cbet-toy-tiny"}  # fmt: skip
