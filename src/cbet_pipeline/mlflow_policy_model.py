"""The policy as an MLflow pyfunc model, logged "from code" so nothing is pickled.

`predict({"observations": [N, T, D] or [N, D], "goals": [N, G, D] (optional)})` returns
actions [N, A]. A visual policy also takes `"images": {camera: [N, T, H, W, 3] or
[N, H, W, 3] uint8}`; its observations are then the robot states. The weights are the
policy folder (config.json + model.pt, and for a visual policy the encoders), an artifact.
"""

import numpy as np
from mlflow.models import set_model
from mlflow.pyfunc import PythonModel

from cbet_pipeline.policy import load_policy


class PolicyModel(PythonModel):
    def load_context(self, context):
        self.policy = load_policy(context.artifacts["policy"])

    def predict(self, context, model_input, params=None):
        obs = np.asarray(model_input["observations"], np.float32)
        goals = model_input.get("goals")
        images = model_input.get("images")
        history = obs if obs.ndim == 3 else obs[:, None, :]
        if images is not None:
            images = {c: np.asarray(v, np.uint8) for c, v in images.items()}
            images = {c: v if v.ndim == 5 else v[:, None] for c, v in images.items()}
        self.policy.reset(len(history))
        for t in range(history.shape[1]):
            if images is None:
                actions = self.policy.act_batch(history[:, t], goals)
            else:
                actions = self.policy.act_batch(
                    history[:, t], goals, images={c: v[:, t] for c, v in images.items()}
                )
        return actions


set_model(PolicyModel())
