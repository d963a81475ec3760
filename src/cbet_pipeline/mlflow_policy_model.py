"""The policy as an MLflow pyfunc model, logged "from code" so nothing is pickled.

`predict({"observations": [N, T, D] or [N, D], "goals": [N, G, D] (optional)})` returns
actions [N, A]. The weights are the policy folder (config.json + model.pt), an artifact.
"""

import numpy as np
from mlflow.models import set_model
from mlflow.pyfunc import PythonModel


class PolicyModel(PythonModel):
    def load_context(self, context):
        from cbet_pipeline.policy import Policy

        self.policy = Policy.load(context.artifacts["policy"])

    def predict(self, context, model_input, params=None):
        obs = np.asarray(model_input["observations"], np.float32)
        goals = model_input.get("goals")
        history = obs if obs.ndim == 3 else obs[:, None, :]
        self.policy.reset(len(history))
        for t in range(history.shape[1]):
            actions = self.policy.act_batch(history[:, t], goals)
        return actions


set_model(PolicyModel())
