"""How precisely a trained keypoint policy's own inputs place the blocks: the read-out gate
applied after training, beside the encode stage's read-outs of the frozen features."""

from __future__ import annotations

import numpy as np
import pyarrow as pa

from cbet_pipeline.data.tables import column_to_numpy
from cbet_pipeline.encoders.diagnostic import DiagnosticConfig, observation_probe_errors
from cbet_pipeline.encoders.features import FeatureMaps
from cbet_pipeline.encoders.fit import split_row_mask
from cbet_pipeline.envs.task import DatasetDescription
from cbet_pipeline.policy import VisualPolicy


def trained_keypoint_readout(
    task: DatasetDescription,
    policy: VisualPolicy,
    features: pa.Table,
    feature_maps: FeatureMaps,
    steps: pa.Table,
    episodes: pa.Table,
    config: DiagnosticConfig | None = None,
    observations: np.ndarray | None = None,
) -> dict[str, float]:
    """{camera, "all_cameras": held-out block-xy error (metres)} of a ridge read-out of the
    trained heads' keypoints, on the encode diagnostic's frames (its default config).
    `observations`: the policy's `observations_of` these steps, if already computed."""
    config = config or DiagnosticConfig()
    if observations is None:
        observations = policy.observations_of(features, steps, feature_maps)
    width = 2 * policy.policy.model.config.keypoints
    parts = {camera: slice(i * width, (i + 1) * width) for i, camera in enumerate(policy.cameras)}
    parts["all_cameras"] = slice(0, width * len(policy.cameras))
    states = column_to_numpy(steps, "state")
    return observation_probe_errors(
        task, np.asarray(observations), parts, states, split_row_mask(steps, episodes, "validation"), config
    )
