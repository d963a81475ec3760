"""The visual policy: a state-based policy on encoded camera frames (and proprio), with the
encoders that make its observations; and `load_policy`, which loads whichever a folder holds."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch

from cbet_pipeline.data.windows import RowSource
from cbet_pipeline.encoders.features import (
    FeatureMaps,
    VisualEncoder,
    observation_matrix,
    observation_rows,
    proprio_matrix,
)
from cbet_pipeline.files import staged_directory
from cbet_pipeline.models.keypoint_cbet import TRAINABLE_STAGES, KeypointCBeT
from cbet_pipeline.policy.folder import (
    CONFIG_FILE,
    FORMAT_VERSION,
    VISUAL_POLICY_FILE,
    WEIGHTS_FILE,
    find_in_download,
    policy_folder,
)
from cbet_pipeline.policy.state import Policy
from cbet_pipeline.tracking.models import download, is_mlflow_uri


class VisualPolicy:
    """C-BeT on camera frames: frames -> BYOL encoders (+ proprio) -> the C-BeT policy.

        policy = VisualPolicy.load("data/06_models/blockpush/visual_cbet")
        policy.reset(num_envs)
        goals = policy.encode(goal_images, goal_states)     # once per goal
        actions = policy.act_batch(states, goals, images={"overhead": ..., "front": ...})

    Two kinds of policy share this interface: one on the pooled 512-D embeddings (`cbet`),
    and one whose keypoint heads read each camera's feature map (`keypoint_cbet`); for the
    latter `encode` runs the frames through the backbone to the map stage and then through
    the trained heads. Only camera frames and the proprio dimensions of the states are read.
    `goals` are already-encoded goal frames, [N, G, obs_dim] or [N, obs_dim]. The folder holds
    `policy/` (a Policy folder) and `encoder/` (a VisualEncoder folder) beside `visual_policy.json`.
    """

    def __init__(self, policy: Policy, encoder: VisualEncoder):
        self.policy = policy
        self.encoder = encoder
        model = policy.model
        if isinstance(model, KeypointCBeT):
            c = model.config
            if tuple(c.cameras) != tuple(encoder.cameras) or c.low_dim != encoder.config.proprio_dim:
                raise ValueError(
                    f"the keypoint policy reads cameras {c.cameras} and {c.low_dim} proprio numbers; the encoder "
                    f"gives {list(encoder.cameras)} and {encoder.config.proprio_dim}"
                )
            if encoder.config.map_stage is None:
                raise ValueError("the keypoint policy reads feature maps; the encoder has no map_stage")
            reads = TRAINABLE_STAGES[c.trainable_stage][0] if c.trainable_stage is not None else None
            if reads is not None and encoder.config.map_stage != reads:
                raise ValueError(f"the policy's trainable {c.trainable_stage} reads {reads} maps; the encoder "
                                 f"gives {encoder.config.map_stage}")  # fmt: skip
        elif encoder.obs_dim != policy.obs_dim:
            raise ValueError(
                f"encoder gives {encoder.obs_dim}-D observations, the policy expects {policy.obs_dim}"
            )

    cameras = property(lambda self: tuple(self.encoder.cameras))
    goal_length = property(lambda self: self.policy.goal_length)
    conditioning = property(lambda self: self.policy.conditioning)
    label_dim = property(lambda self: self.policy.label_dim)
    window = property(lambda self: self.policy.window)
    obs_dim = property(lambda self: self.policy.obs_dim)
    metadata = property(lambda self: self.policy.metadata)

    @property
    def frame_sizes(self) -> set[int]:
        """The camera frame sizes (pixels) its encoders were fitted on, which rollouts must render."""
        return {c.image_size for c in self.encoder.byol_configs.values()}

    @property
    def reads_maps(self) -> bool:
        """Whether the policy reads feature maps through keypoint heads (else pooled embeddings)."""
        return isinstance(self.policy.model, KeypointCBeT)

    def seed(self, seed: int) -> None:
        self.policy.seed(seed)

    def reset(self, num_envs: int = 1) -> None:
        self.policy.reset(num_envs)

    @torch.no_grad()
    def encode(self, images: dict[str, np.ndarray], states: np.ndarray) -> np.ndarray:
        """The visual observations [N, obs_dim] of frames {camera: uint8 [N, H, W, 3]} and states [N, S]."""
        if not self.reads_maps:
            return self.encoder.encode(images, states)
        low = torch.as_tensor(self.encoder.proprio(states))
        return self.policy.model.observation_features(self.encoder.feature_maps(images), low).numpy()

    def observation_rows_of(
        self, features, steps, feature_maps: FeatureMaps | None = None
    ) -> np.ndarray | RowSource:
        """`observations_of`, without the [rows, obs_dim] matrix where there is none to compute:
        pooled-embedding observations are assembled per row asked for (`observation_rows`)."""
        if not self.reads_maps:
            return observation_rows(features, steps, self.encoder.config)
        return self.observations_of(features, steps, feature_maps)

    @torch.no_grad()
    def observations_of(self, features, steps, feature_maps: FeatureMaps | None = None,
                        batch_size: int = 4096) -> np.ndarray:  # fmt: skip
        """[steps rows, obs_dim]: every recorded step's observation, from the encode stage's
        features table (and its feature maps, for a keypoint policy), as `encode` would give it."""
        if not self.reads_maps:
            return observation_matrix(features, steps, self.encoder.config)
        if feature_maps is None:
            raise ValueError("a keypoint policy's observations need the encode stage's feature maps")
        feature_maps.check_rows(steps)
        low = torch.as_tensor(proprio_matrix(features, steps, self.encoder.config))
        parts = []
        for i in range(0, len(low), batch_size):
            maps = {c: torch.as_tensor(feature_maps.maps[c][i : i + batch_size]) for c in self.cameras}
            parts.append(self.policy.model.observation_features(maps, low[i : i + batch_size]).numpy())
        return np.concatenate(parts) if parts else np.zeros((0, self.obs_dim), np.float32)

    def act_batch(
        self,
        observations: np.ndarray,
        goals: np.ndarray | None = None,
        labels: np.ndarray | None = None,
        images: dict[str, np.ndarray] | None = None,
        active: np.ndarray | None = None,
    ) -> np.ndarray:
        """observations: robot states [N, S] (for proprioception); images: this step's frames.
        Only `active` rows' frames are encoded (the encoder is most of a step's cost)."""
        if images is None:
            raise ValueError(f"a visual policy needs this step's camera frames ({list(self.cameras)})")
        if active is None:
            encoded = self.encode(images, observations)
        else:  # rows not wanted are zeros: their actions are not computed either
            rows = np.flatnonzero(np.asarray(active, bool))
            encoded = np.zeros((len(observations), self.obs_dim), np.float32)
            if len(rows):
                encoded[rows] = self.encode({c: frames[rows] for c, frames in images.items()},
                                            np.asarray(observations)[rows])  # fmt: skip
        return self.policy.act_batch(encoded, goals, labels, active=active)

    def save(self, model_dir: str | Path) -> Path:
        model_dir = Path(model_dir)
        with staged_directory(model_dir) as tmp:
            self.policy.save(tmp / "policy")
            self.encoder.save(tmp / "encoder")
            (tmp / VISUAL_POLICY_FILE).write_text(json.dumps({"format_version": FORMAT_VERSION}))
        return model_dir

    @classmethod
    def load(
        cls, source: str | Path, temperature: float | None = None, seed: int | None = None
    ) -> VisualPolicy:
        root = policy_folder(source, VISUAL_POLICY_FILE)
        return cls(Policy.load(root / "policy", temperature, seed), VisualEncoder.load(root / "encoder"))


def load_policy(source: str | Path, temperature: float | None = None, seed: int | None = None):
    """A Policy or a VisualPolicy, whichever `source` (folder or MLflow URI) holds.

    A local folder is looked at itself, never beneath it."""
    folder = Path(source)
    if is_mlflow_uri(source):
        local = download(str(source))
        folder = (find_in_download(local, VISUAL_POLICY_FILE)
                  or find_in_download(local, CONFIG_FILE, beside=WEIGHTS_FILE) or local)  # fmt: skip
    if (folder / VISUAL_POLICY_FILE).is_file():
        return VisualPolicy.load(folder, temperature, seed)
    return Policy.load(folder, temperature, seed)
