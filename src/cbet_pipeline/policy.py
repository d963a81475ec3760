"""A trained C-BeT as a policy: load it, reset it, ask it for actions given a goal.

    policy = Policy.load("data/06_models/blockpush/cbet")      # or "models:/cbet-blockpush/1"
    policy.reset()
    action = policy.act(observation, goal)                      # goal: [G, obs_dim] or [obs_dim]
    actions = policy.act_batch(observations, goals)             # N environments at once

The policy keeps its own history of the last T observations per environment, normalises
and masks observations and goals exactly as in training, and samples from the bin
distribution at its temperature (1 by default, as the authors do).

A model folder holds `config.json` (the model config, normaliser, bin centres, policy
settings) and `model.pt` (a state dict of tensors, loaded with `weights_only=True`).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import torch

from cbet_pipeline.data.windows import Normalizer, keep_mask
from cbet_pipeline.files import staged_directory
from cbet_pipeline.models.cbet import CBeT, CBeTConfig
from cbet_pipeline.models.gcbc import GCBC, GCBCConfig

# Every model behind the policy interface: config class, network class. A network has
# `act(obs, goal, label, bin_centers, temperature, generator)` and `losses(batch, bin_centers)`.
ARCHITECTURES = {"cbet": (CBeTConfig, CBeT), "gcbc": (GCBCConfig, GCBC)}

FORMAT_VERSION = 1
CONFIG_FILE = "config.json"
WEIGHTS_FILE = "model.pt"


class Policy:
    def __init__(
        self,
        model: CBeT | GCBC,
        normalizer: Normalizer,
        bin_centers: np.ndarray,
        temperature: float = 1.0,
        seed: int | None = None,
        metadata: dict | None = None,
    ):
        self.model = model.eval()
        self.config: CBeTConfig | GCBCConfig = model.config
        self.architecture = next(name for name, (_, net) in ARCHITECTURES.items() if isinstance(model, net))
        self.normalizer = normalizer
        self.bin_centers = torch.as_tensor(np.asarray(bin_centers, np.float32))
        self.temperature = float(temperature)
        self.metadata = dict(metadata or {})
        self.generator = torch.Generator()
        if seed is not None:
            self.generator.manual_seed(seed)
        d = self.config.obs_dim
        self._mean = torch.as_tensor(normalizer.mean)
        self._std = torch.as_tensor(normalizer.std)
        self._obs_mask = torch.as_tensor(keep_mask(d, self.config.obs_keep))
        self._goal_mask = torch.as_tensor(keep_mask(d, self.config.goal_keep))
        self._history: torch.Tensor | None = None
        self._filled = 0

    # ---------------------------------------------------------------- properties
    @property
    def goal_length(self) -> int:
        return self.config.goal_length

    @property
    def window(self) -> int:
        return self.config.window

    @property
    def obs_dim(self) -> int:
        return self.config.obs_dim

    @property
    def conditioning(self) -> str:
        """"goal", "none" (BeT) or "label" (one-hot labels instead of goals)."""
        return self.config.conditioning

    @property
    def label_dim(self) -> int:
        return self.config.label_dim

    # ------------------------------------------------------------------ acting
    def seed(self, seed: int) -> None:
        """Reseed the action sampling, so rollouts repeat exactly."""
        self.generator.manual_seed(int(seed))

    def reset(self, num_envs: int = 1) -> None:
        """Forget the observation history; the next call starts `num_envs` new episodes."""
        self._history = torch.zeros(num_envs, self.window, self.obs_dim)
        self._filled = 0

    def _normalise(self, x: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
        return (x - self._mean) / self._std * mask

    def _goal_tensor(self, goals: np.ndarray | None, n: int) -> torch.Tensor | None:
        if goals is None or self.config.conditioning != "goal":
            return None
        g = torch.as_tensor(np.asarray(goals, np.float32))
        if g.ndim == 2 and g.shape == (n, self.obs_dim):
            g = g[:, None, :].expand(n, self.goal_length, self.obs_dim)  # one frame per env, repeated
        if g.shape != (n, self.goal_length, self.obs_dim):
            raise ValueError(
                f"goals must be [N, G, obs_dim] = [{n}, {self.goal_length}, {self.obs_dim}] or [N, obs_dim], "
                f"got {tuple(g.shape)}"
            )
        if not torch.isfinite(g).all():
            raise ValueError("goals hold non-finite values")
        return self._normalise(g, self._goal_mask)

    @torch.no_grad()
    def act_batch(
        self, observations: np.ndarray, goals: np.ndarray | None = None, labels: np.ndarray | None = None
    ) -> np.ndarray:
        """observations [N, obs_dim], goals [N, G, obs_dim] or [N, obs_dim] -> actions [N, A]."""
        obs = torch.as_tensor(np.asarray(observations, np.float32))
        if obs.ndim != 2 or obs.shape[1] != self.obs_dim:
            raise ValueError(f"observations must be [N, {self.obs_dim}], got {tuple(obs.shape)}")
        if not torch.isfinite(obs).all():
            raise ValueError("observations hold non-finite values")
        n = obs.shape[0]
        if self._history is None or self._history.shape[0] != n:
            self.reset(n)
        obs = self._normalise(obs, self._obs_mask)
        if self._filled == 0:
            self._history[:] = obs[:, None, :]  # pad the first window with the first observation
        else:
            self._history = torch.cat([self._history[:, 1:], obs[:, None, :]], dim=1)
        self._filled += 1
        goal = self._goal_tensor(goals, n)
        label = None if labels is None else torch.as_tensor(np.asarray(labels, np.float32))
        if self.conditioning == "label" and label is None:
            raise ValueError(f"this policy is label-conditioned: pass labels [N, {self.label_dim}]")
        actions = self.model.act(self._history, goal, label, self.bin_centers, self.temperature, self.generator)
        return actions.numpy()

    def act(
        self, observation: np.ndarray, goal: np.ndarray | None = None, label: np.ndarray | None = None
    ) -> np.ndarray:
        """One environment: observation [obs_dim], goal [G, obs_dim] or [obs_dim] -> action [A]."""
        goals = None
        if goal is not None:
            goal = np.asarray(goal, np.float32)
            if goal.ndim == 1:
                goal = np.repeat(goal[None], self.goal_length, axis=0)
            goals = goal[None]
        labels = None if label is None else np.asarray(label, np.float32)[None]
        return self.act_batch(np.asarray(observation, np.float32)[None], goals, labels)[0]

    # ------------------------------------------------------------- save / load
    def save(self, model_dir: str | Path) -> Path:
        """Write config.json + model.pt into `model_dir`, replacing it atomically."""
        model_dir = Path(model_dir)
        with staged_directory(model_dir) as tmp:
            payload = {
                "format_version": FORMAT_VERSION,
                "architecture": self.architecture,
                "model": json.loads(self.config.to_json()),
                "normalizer": self.normalizer.to_dict(),
                "bin_centers": self.bin_centers.tolist(),
                "temperature": self.temperature,
                "metadata": self.metadata,
            }
            (tmp / CONFIG_FILE).write_text(json.dumps(payload, indent=1))
            torch.save(self.model.state_dict(), tmp / WEIGHTS_FILE)
        return model_dir

    @classmethod
    def load(cls, source: str | Path, temperature: float | None = None, seed: int | None = None) -> Policy:
        """From a model folder, or an MLflow URI (`runs:/<id>/policy`, `models:/<name>/<version>`)."""
        model_dir = _resolve(source)
        config_path = model_dir / CONFIG_FILE
        try:
            payload = json.loads(config_path.read_text())
        except (OSError, json.JSONDecodeError) as err:
            raise ValueError(f"{config_path}: cannot read the policy config ({err})") from err
        if payload.get("format_version") != FORMAT_VERSION:
            raise ValueError(f"{config_path}: unsupported policy format {payload.get('format_version')!r}")
        architecture = payload.get("architecture", "cbet")
        if architecture not in ARCHITECTURES:
            raise ValueError(f"{config_path}: unknown architecture {architecture!r}; known: {sorted(ARCHITECTURES)}")
        config_cls, net_cls = ARCHITECTURES[architecture]
        model = net_cls(config_cls.from_dict(payload["model"]))
        state = torch.load(model_dir / WEIGHTS_FILE, weights_only=True, map_location="cpu")
        model.load_state_dict(state)
        return cls(
            model,
            Normalizer.from_dict(payload["normalizer"]),
            np.asarray(payload["bin_centers"], np.float32),
            temperature=payload.get("temperature", 1.0) if temperature is None else temperature,
            seed=seed,
            metadata=payload.get("metadata"),
        )


def _download(source: str | Path) -> Path:
    """`source` itself, or a local copy of the MLflow artifacts it names."""
    text = str(source)
    if "://" in text or text.startswith(("runs:/", "models:/")):
        import mlflow

        return Path(mlflow.artifacts.download_artifacts(artifact_uri=text))
    return Path(source)


def _resolve(source: str | Path) -> Path:
    """A local model folder for `source`, downloading MLflow artifacts when given a URI."""
    local = _download(source)
    if (local / CONFIG_FILE).is_file():
        return local
    found = sorted(p.parent for p in local.rglob(CONFIG_FILE) if (p.parent / WEIGHTS_FILE).is_file())
    if not found:
        raise FileNotFoundError(f"{source}: no policy ({CONFIG_FILE} + {WEIGHTS_FILE}) found")
    return found[0]


VISUAL_POLICY_FILE = "visual_policy.json"


class VisualPolicy:
    """C-BeT on camera embeddings: frames -> BYOL encoders (+ proprio) -> the C-BeT policy.

        policy = VisualPolicy.load("data/06_models/blockpush/visual_cbet")
        policy.reset(num_envs)
        actions = policy.act_batch(states, goal_features, images={"overhead": ..., "front": ...})

    `goals` are already-encoded goal frames, [N, G, obs_dim] (encode the goal images once with
    `policy.encode`). The folder holds `policy/` (a Policy folder) and `encoder/` (a
    VisualEncoder folder) beside `visual_policy.json`.
    """

    def __init__(self, policy: Policy, encoder):
        if encoder.obs_dim != policy.obs_dim:
            raise ValueError(
                f"encoder gives {encoder.obs_dim}-D observations, the policy expects {policy.obs_dim}"
            )
        self.policy = policy
        self.encoder = encoder

    cameras = property(lambda self: self.encoder.cameras)
    goal_length = property(lambda self: self.policy.goal_length)
    window = property(lambda self: self.policy.window)
    obs_dim = property(lambda self: self.policy.obs_dim)
    metadata = property(lambda self: self.policy.metadata)

    def seed(self, seed: int) -> None:
        self.policy.seed(seed)

    def reset(self, num_envs: int = 1) -> None:
        self.policy.reset(num_envs)

    def encode(self, images: dict[str, np.ndarray], states: np.ndarray) -> np.ndarray:
        """The visual observations of frames {camera: uint8 [N, H, W, 3]} and states [N, S]."""
        return self.encoder.encode(images, states)

    def act_batch(
        self,
        observations: np.ndarray,
        goals: np.ndarray | None = None,
        labels: np.ndarray | None = None,
        images: dict[str, np.ndarray] | None = None,
    ) -> np.ndarray:
        """observations: robot states [N, S] (for proprioception); images: this step's frames."""
        if images is None:
            raise ValueError(f"a visual policy needs this step's camera frames ({list(self.cameras)})")
        return self.policy.act_batch(self.encode(images, observations), goals, labels)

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
        from cbet_pipeline.encoders.features import VisualEncoder

        local = _download(source)
        found = [local] if (local / VISUAL_POLICY_FILE).is_file() else sorted(
            p.parent for p in local.rglob(VISUAL_POLICY_FILE))  # fmt: skip
        if not found:
            raise FileNotFoundError(f"{source}: no visual policy ({VISUAL_POLICY_FILE}) found")
        root = found[0]
        return cls(Policy.load(root / "policy", temperature, seed), VisualEncoder.load(root / "encoder"))


def load_policy(source: str | Path, temperature: float | None = None, seed: int | None = None):
    """A Policy or a VisualPolicy, whichever `source` (folder or MLflow URI) holds."""
    local = _download(source)
    if (local / VISUAL_POLICY_FILE).is_file() or any(local.rglob(VISUAL_POLICY_FILE)):
        return VisualPolicy.load(local, temperature, seed)
    return Policy.load(local, temperature, seed)
