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

import dataclasses
import json
import math
import pickle
import zipfile
from pathlib import Path

import numpy as np
import torch

from cbet_pipeline.configs import is_int
from cbet_pipeline.data.windows import Normalizer, ObservationProcessor, RowSource
from cbet_pipeline.encoders.features import (
    FeatureMaps,
    VisualEncoder,
    observation_matrix,
    observation_rows,
    proprio_matrix,
)
from cbet_pipeline.files import staged_directory
from cbet_pipeline.models.cbet import CBeT, CBeTConfig
from cbet_pipeline.models.gcbc import GCBC, GCBCConfig
from cbet_pipeline.models.keypoint_cbet import TRAINABLE_STAGES, KeypointCBeT
from cbet_pipeline.models.registry import ARCHITECTURES, architecture_of

FORMAT_VERSION = 1
CONFIG_FILE = "config.json"
WEIGHTS_FILE = "model.pt"
# weights and config.json's model may differ by this much before the sizes are refused
SIZE_SLACK_BYTES = 2**20
# a config.json is kilobytes (the bin centres and normaliser); refuse before parsing more
MAX_CONFIG_BYTES = 64 * 2**20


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
        self.architecture = architecture_of(model)
        self.normalizer = normalizer
        self.bin_centers = torch.as_tensor(np.asarray(bin_centers, np.float32))
        self.temperature = float(temperature)
        self.metadata = dict(metadata or {})
        self.generator = torch.Generator()
        if seed is not None:
            self.generator.manual_seed(seed)
        self.processor = ObservationProcessor(normalizer, self.config.obs_keep, self.config.goal_keep)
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
        """ "goal", "none" (BeT) or "label" (one-hot labels instead of goals)."""
        return self.config.conditioning

    @property
    def label_dim(self) -> int:
        return self.config.label_dim

    @property
    def cameras(self) -> tuple[str, ...]:
        """None: a state-based policy sees no camera (a `VisualPolicy` wraps one that does)."""
        return ()

    # ------------------------------------------------------------------ acting
    def seed(self, seed: int) -> None:
        """Reseed the action sampling, so rollouts repeat exactly."""
        self.generator.manual_seed(int(seed))

    def reset(self, num_envs: int = 1) -> None:
        """Forget the observation history; the next call starts `num_envs` new episodes."""
        self._history = torch.zeros(num_envs, self.window, self.obs_dim)
        self._filled = 0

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
        return self.processor.goals(g)

    @torch.no_grad()
    def act_batch(
        self,
        observations: np.ndarray,
        goals: np.ndarray | None = None,
        labels: np.ndarray | None = None,
        images: dict[str, np.ndarray] | None = None,
        active: np.ndarray | None = None,
    ) -> np.ndarray:
        """observations [N, obs_dim], goals [N, G, obs_dim] or [N, obs_dim] -> actions [N, A].
        `images` is not read: a state-based policy has no cameras. `active` [N] bool: the rows
        whose actions are wanted; the others (envs whose episode ended) get zeros and cost nothing
        but their history update."""
        obs = torch.as_tensor(np.asarray(observations, np.float32))
        if obs.ndim != 2 or obs.shape[1] != self.obs_dim:
            raise ValueError(f"observations must be [N, {self.obs_dim}], got {tuple(obs.shape)}")
        if not torch.isfinite(obs).all():
            raise ValueError("observations hold non-finite values")
        n = obs.shape[0]
        if self._history is None or self._history.shape[0] != n:
            self.reset(n)
        obs = self.processor.observations(obs)
        if self._filled == 0:
            self._history[:] = obs[:, None, :]  # pad the first window with the first observation
        else:
            self._history = torch.cat([self._history[:, 1:], obs[:, None, :]], dim=1)
        self._filled += 1
        goal = self._goal_tensor(goals, n)
        label = None if labels is None else torch.as_tensor(np.asarray(labels, np.float32))
        if self.conditioning == "label" and label is None:
            raise ValueError(f"this policy is label-conditioned: pass labels [N, {self.label_dim}]")
        if active is not None:  # only the rows still wanted; the others' actions stay zero
            rows = torch.as_tensor(np.flatnonzero(np.asarray(active, bool)))
            actions = torch.zeros(n, self.config.action_dim)
            if len(rows):
                actions[rows] = self._act(self._history[rows], None if goal is None else goal[rows],
                                          None if label is None else label[rows])  # fmt: skip
            return actions.numpy()
        return self._act(self._history, goal, label).numpy()

    def _act(
        self, history: torch.Tensor, goal: torch.Tensor | None, label: torch.Tensor | None
    ) -> torch.Tensor:
        return self.model.act(history, goal, label, self.bin_centers, self.temperature, self.generator)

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
        """From a model folder, or an MLflow URI (`runs:/<id>/policy`, `models:/<name>/<version>`).

        Everything is checked here, so a damaged folder fails now, naming the file and the
        field, rather than at the first `act`. A local folder must itself hold config.json.
        """
        model_dir = _policy_folder(source, CONFIG_FILE, beside=WEIGHTS_FILE)
        config_path = model_dir / CONFIG_FILE
        try:
            if config_path.stat().st_size > MAX_CONFIG_BYTES:
                raise ValueError(f"{config_path.stat().st_size:,} bytes, more than a policy config holds "
                                 f"({MAX_CONFIG_BYTES:,})")  # fmt: skip
            payload = json.loads(config_path.read_bytes().decode("utf-8"))
        except RecursionError:
            raise ValueError(f"{config_path}: cannot read the policy config (JSON nested too deep)") from None
        except (OSError, ValueError) as err:  # UnicodeDecodeError and JSONDecodeError are ValueErrors
            raise ValueError(f"{config_path}: cannot read the policy config ({err})") from err
        try:
            architecture, config, normalizer, bin_centers, saved_temperature = _checked_config(payload)
        except ValueError as err:
            raise ValueError(f"{config_path}: {err}") from err
        if temperature is not None:
            temperature = _checked_temperature(temperature, "temperature")
        try:
            # config.json may describe a giant: nothing allocated yet
            expected = _model_size(architecture, config)
        except (TypeError, ValueError, RuntimeError) as err:  # a value the network refuses, e.g. dropout
            raise ValueError(f"{config_path}: model: {err}") from err
        _check_weights_size(model_dir / WEIGHTS_FILE, expected, config_path)
        model = ARCHITECTURES[architecture][1](config)
        _load_weights(model, model_dir / WEIGHTS_FILE)
        return cls(
            model,
            normalizer,
            bin_centers,
            temperature=saved_temperature if temperature is None else temperature,
            seed=seed,
            metadata=payload.get("metadata"),
        )


# --------------------------------------------------------- checking a policy folder
CONFIG_FIELDS = {
    "format_version",
    "architecture",
    "model",
    "normalizer",
    "bin_centers",
    "temperature",
    "metadata",
}
REQUIRED_CONFIG_FIELDS = ("format_version", "model", "normalizer", "bin_centers")
POSITIVE_INT_FIELDS = ("obs_dim", "action_dim", "n_bins", "window", "goal_length", "n_layer", "n_head", "n_embd",
                       "hidden")  # fmt: skip


def _checked_config(payload: object) -> tuple[str, CBeTConfig | GCBCConfig, Normalizer, np.ndarray, float]:
    """architecture, model config, normaliser, bin centres and temperature of a parsed config.json,
    each checked against the model config; a ValueError names the offending field."""
    if not isinstance(payload, dict):
        raise ValueError(f"expected a JSON object, got {type(payload).__name__}")
    unknown = sorted(set(payload) - CONFIG_FIELDS)
    if unknown:
        raise ValueError(f"unknown field(s) {unknown}; known: {sorted(CONFIG_FIELDS)}")
    missing = [name for name in REQUIRED_CONFIG_FIELDS if name not in payload]
    if missing:
        raise ValueError(f"missing field(s) {missing}")
    if payload["format_version"] != FORMAT_VERSION:
        raise ValueError(f"format_version: unsupported policy format {payload['format_version']!r}")
    architecture = payload.get("architecture", "cbet")
    if architecture not in ARCHITECTURES:
        raise ValueError(
            f"architecture: unknown architecture {architecture!r}; known: {sorted(ARCHITECTURES)}"
        )
    config = _checked_model_config(ARCHITECTURES[architecture][0], payload["model"])
    normalizer = _checked_normalizer(payload["normalizer"], config.obs_dim)
    bin_centers = _checked_bin_centers(payload["bin_centers"], config)
    temperature = _checked_temperature(payload.get("temperature", 1.0), "temperature")
    if not isinstance(payload.get("metadata", {}), dict):
        raise ValueError("metadata: expected a JSON object")
    return architecture, config, normalizer, bin_centers, temperature


def _checked_model_config(
    config_cls: type[CBeTConfig] | type[GCBCConfig], data: object
) -> CBeTConfig | GCBCConfig:
    if not isinstance(data, dict):
        raise ValueError(f"model: expected a JSON object of {config_cls.__name__} fields")
    known = {f.name for f in dataclasses.fields(config_cls)}
    unknown = sorted(set(data) - known)
    if unknown:
        raise ValueError(
            f"model: unknown field(s) {unknown} for {config_cls.__name__}; known: {sorted(known)}"
        )
    for name in POSITIVE_INT_FIELDS:
        if name in data and not (is_int(data[name]) and data[name] > 0):
            raise ValueError(f"model.{name}: expected a positive integer, got {data[name]!r}")
    try:
        config = config_cls.from_dict(data)
    except (TypeError, ValueError) as err:  # a missing field, or the config's own checks
        raise ValueError(f"model: {err}") from err
    for name in ("obs_keep", "goal_keep", "latest_only"):
        _check_kept_dims(f"model.{name}", getattr(config, name, None), config.obs_dim)
    return config


def _check_kept_dims(field: str, keep: object, obs_dim: int) -> None:
    """`keep` is None (every dimension) or distinct indices into the observation."""
    if keep is None:
        return
    if not isinstance(keep, list) or not all(is_int(i) for i in keep):
        raise ValueError(f"{field}: expected a list of dimension indices or null, got {keep!r}")
    outside = [i for i in keep if not 0 <= i < obs_dim]
    if outside:
        raise ValueError(f"{field}: indices {outside} outside [0, model.obs_dim = {obs_dim})")
    if len(set(keep)) != len(keep):
        raise ValueError(f"{field}: repeated indices in {keep}")


def _checked_normalizer(data: object, obs_dim: int) -> Normalizer:
    if not isinstance(data, dict) or sorted(data) != ["mean", "std"]:
        raise ValueError('normalizer: expected {"mean": [obs_dim numbers], "std": [obs_dim numbers]}')
    for name in ("mean", "std"):
        try:
            values = np.asarray(data[name], np.float32)
        except (TypeError, ValueError) as err:
            raise ValueError(f"normalizer.{name}: expected {obs_dim} numbers ({err})") from err
        if values.shape != (obs_dim,):
            raise ValueError(
                f"normalizer.{name}: expected {obs_dim} values (model.obs_dim), got shape {values.shape}"
            )
        if not np.isfinite(values).all():
            raise ValueError(
                f"normalizer.{name}: non-finite values at dims {np.flatnonzero(~np.isfinite(values)).tolist()}"
            )
        if name == "std" and (values <= 0).any():
            raise ValueError(
                f"normalizer.std: must be > 0; dims {np.flatnonzero(values <= 0).tolist()} are not"
            )
    return Normalizer.from_dict(data)


def _checked_bin_centers(data: object, config: CBeTConfig | GCBCConfig) -> np.ndarray:
    """[n_bins, action_dim] for C-BeT; GCBC keeps whatever bins it was trained beside."""
    rows = config.n_bins if isinstance(config, CBeTConfig) else None
    want = f"[{rows if rows else 'K'}, {config.action_dim}] (model.n_bins, model.action_dim)"
    try:
        centers = np.asarray(data, np.float32)
    except (TypeError, ValueError) as err:
        raise ValueError(f"bin_centers: expected {want} numbers ({err})") from err
    if (
        centers.ndim != 2
        or centers.shape[1] != config.action_dim
        or (rows is not None and len(centers) != rows)
    ):
        raise ValueError(f"bin_centers: expected shape {want}, got {centers.shape}")
    if not np.isfinite(centers).all():
        raise ValueError(
            f"bin_centers: non-finite values in rows {np.flatnonzero(~np.isfinite(centers).all(1)).tolist()}"
        )
    return centers


def _checked_temperature(value: object, field: str) -> float:
    """A finite temperature >= 0; 0 samples the most likely bin (see `sample_actions`)."""
    if not (
        isinstance(value, int | float) and not isinstance(value, bool) and math.isfinite(value) and value >= 0
    ):
        raise ValueError(f"{field}: expected a finite number >= 0, got {value!r}")
    return float(value)


def _few(names: list[str], n: int = 4) -> str:
    return ", ".join(names[:n]) + (f" and {len(names) - n} more" if len(names) > n else "")


def _model_size(architecture: str, config: CBeTConfig | GCBCConfig) -> tuple[int, int]:
    """(parameters, bytes) of the model `config` describes, built on the meta device, which
    allocates nothing. Both are affine in n_layer, so a deep model is sized from one and two
    layers: building 10^6 blocks, even on the meta device, takes minutes."""
    build = ARCHITECTURES[architecture][1]

    def size(c: CBeTConfig | GCBCConfig) -> tuple[int, int]:
        with torch.device("meta"):
            tensors = build(c).state_dict().values()
        return sum(t.numel() for t in tensors), sum(t.numel() * t.element_size() for t in tensors)

    layers = getattr(config, "n_layer", 1)
    if layers <= 2:
        return size(config)
    one, two = size(dataclasses.replace(config, n_layer=1)), size(dataclasses.replace(config, n_layer=2))
    return tuple(a + (layers - 1) * (b - a) for a, b in zip(one, two))  # type: ignore[return-value]


def _check_weights_size(weights_path: Path, expected: tuple[int, int], config_path: Path) -> None:
    """Refuse weights whose declared size is far from the model's, before anything is
    allocated or decompressed: torch.save writes a zip with one entry per tensor storage, and
    its central directory states each entry's size uncompressed (a 4 MB file can hold 3 GiB of
    zeros). A small difference is left to `_load_weights`, which names the tensors."""
    if not weights_path.is_file():
        raise FileNotFoundError(f"{weights_path}: no weights beside {CONFIG_FILE}")
    parameters, want = expected
    try:
        with zipfile.ZipFile(weights_path) as archive:
            held = sum(i.file_size for i in archive.infolist() if "/data/" in i.filename)
    except (zipfile.BadZipFile, OSError) as err:
        raise ValueError(f"{weights_path}: not a torch.save file (a zip archive) ({err})") from None
    if held > 2 * want + SIZE_SLACK_BYTES or want > 2 * held + SIZE_SLACK_BYTES:
        raise ValueError(f"{weights_path}: holds {held:,} bytes of tensors (uncompressed); the model of "
                         f"{config_path.name} has {want:,} ({parameters:,} parameters)")  # fmt: skip


def _load_weights(model: CBeT | GCBC, weights_path: Path) -> None:
    """Load `weights_path` (found and sized by `_check_weights_size`) into `model`, refusing
    weights of another shape or non-finite ones."""
    try:
        state = torch.load(weights_path, weights_only=True, map_location="cpu")
    except (RuntimeError, EOFError, ValueError, pickle.UnpicklingError) as err:
        raise ValueError(f"{weights_path}: cannot read the weights ({err})") from err
    if not isinstance(state, dict) or not all(isinstance(v, torch.Tensor) for v in state.values()):
        raise ValueError(f"{weights_path}: expected a state dict of tensors")
    expected = model.state_dict()
    problems = []
    if missing := sorted(set(expected) - set(state)):
        problems.append(f"missing {_few(missing)}")
    if unexpected := sorted(set(state) - set(expected)):
        problems.append(f"unexpected {_few(unexpected)}")
    if wrong := [f"{k} {tuple(state[k].shape)} (model: {tuple(v.shape)})" for k, v in expected.items()
                 if k in state and state[k].shape != v.shape]:  # fmt: skip
        problems.append(f"wrong shape {_few(wrong)}")
    if problems:
        raise ValueError(
            f"{weights_path}: the weights do not fit the model of {CONFIG_FILE}: {'; '.join(problems)}"
        )
    if nonfinite := sorted(
        k for k, v in state.items() if v.is_floating_point() and not torch.isfinite(v).all()
    ):
        raise ValueError(f"{weights_path}: non-finite weights in {_few(nonfinite)}")
    model.load_state_dict(state)


# ---------------------------------------------------------------- finding the folder
def _is_mlflow_uri(source: str | Path) -> bool:
    text = str(source)
    return "://" in text or text.startswith(("runs:/", "models:/"))


def _download(uri: str) -> Path:
    """A local copy of the MLflow artifacts `uri` names."""
    import mlflow

    return Path(mlflow.artifacts.download_artifacts(artifact_uri=uri))


def _find_in_download(root: Path, marker: str, beside: str | None = None) -> Path | None:
    """The folder of an MLflow download holding `marker` (and `beside`): the download
    itself, or the first folder beneath it (a logged model keeps it under artifacts/)."""
    if (root / marker).is_file():
        return root
    found = sorted(p.parent for p in root.rglob(marker) if beside is None or (p.parent / beside).is_file())
    return found[0] if found else None


def _policy_folder(source: str | Path, marker: str, beside: str | None = None) -> Path:
    """The local folder of `source`: a local folder is taken as it is and must hold `marker`;
    only an MLflow download is searched, since its layout is MLflow's."""
    if _is_mlflow_uri(source):
        folder = _find_in_download(_download(str(source)), marker, beside)
        if folder is None:
            raise FileNotFoundError(f"{source}: no {marker} in the downloaded MLflow artifacts")
        return folder
    folder = Path(source)
    if not (folder / marker).is_file():
        raise FileNotFoundError(f"{folder}: not a policy folder (no {marker} in it)")
    return folder


VISUAL_POLICY_FILE = "visual_policy.json"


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
        root = _policy_folder(source, VISUAL_POLICY_FILE)
        return cls(Policy.load(root / "policy", temperature, seed), VisualEncoder.load(root / "encoder"))


def load_policy(source: str | Path, temperature: float | None = None, seed: int | None = None):
    """A Policy or a VisualPolicy, whichever `source` (folder or MLflow URI) holds.

    A local folder is looked at itself, never beneath it."""
    folder = Path(source)
    if _is_mlflow_uri(source):
        download = _download(str(source))
        folder = (_find_in_download(download, VISUAL_POLICY_FILE)
                  or _find_in_download(download, CONFIG_FILE, beside=WEIGHTS_FILE) or download)  # fmt: skip
    if (folder / VISUAL_POLICY_FILE).is_file():
        return VisualPolicy.load(folder, temperature, seed)
    return Policy.load(folder, temperature, seed)
