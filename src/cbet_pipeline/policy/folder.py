"""A policy folder on disk: its file names, reading and checking config.json and model.pt, and
finding the folder (a local path, or an MLflow URI downloaded first).

Checks live here, apart from the acting code: a policy folder comes from anywhere (a run, a
colleague, an MLflow registry), so every field is checked against the model config before
anything is allocated, and an error names the file and the field."""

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
from cbet_pipeline.data.windows import Normalizer
from cbet_pipeline.models.cbet import CBeT, CBeTConfig
from cbet_pipeline.models.gcbc import GCBC, GCBCConfig
from cbet_pipeline.models.registry import ARCHITECTURES
from cbet_pipeline.tracking.models import download, is_mlflow_uri

FORMAT_VERSION = 1
CONFIG_FILE = "config.json"
WEIGHTS_FILE = "model.pt"
VISUAL_POLICY_FILE = "visual_policy.json"
# weights and config.json's model may differ by this much before the sizes are refused
SIZE_SLACK_BYTES = 2**20
# a config.json is kilobytes (the bin centres and normaliser); refuse before parsing more
MAX_CONFIG_BYTES = 64 * 2**20


def load_checked_folder(model_dir: Path) -> tuple[CBeT | GCBC, Normalizer, np.ndarray, float, dict | None]:
    """(model with its weights, normaliser, bin centres, temperature, metadata) of a policy folder,
    everything checked now, so a damaged folder fails naming the file and the field rather than
    at the first `act`."""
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
    try:
        # config.json may describe a giant: nothing allocated yet
        expected = _model_size(architecture, config)
    except (TypeError, ValueError, RuntimeError) as err:  # a value the network refuses, e.g. dropout
        raise ValueError(f"{config_path}: model: {err}") from err
    _check_weights_size(model_dir / WEIGHTS_FILE, expected, config_path)
    model = ARCHITECTURES[architecture][1](config)
    _load_weights(model, model_dir / WEIGHTS_FILE)
    return model, normalizer, bin_centers, saved_temperature, payload.get("metadata")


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
    temperature = checked_temperature(payload.get("temperature", 1.0), "temperature")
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


def checked_temperature(value: object, field: str) -> float:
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
def find_in_download(root: Path, marker: str, beside: str | None = None) -> Path | None:
    """The folder of an MLflow download holding `marker` (and `beside`): the download
    itself, or the first folder beneath it (a logged model keeps it under artifacts/)."""
    if (root / marker).is_file():
        return root
    found = sorted(p.parent for p in root.rglob(marker) if beside is None or (p.parent / beside).is_file())
    return found[0] if found else None


def policy_folder(source: str | Path, marker: str, beside: str | None = None) -> Path:
    """The local folder of `source`: a local folder is taken as it is and must hold `marker`;
    only an MLflow download is searched, since its layout is MLflow's."""
    if is_mlflow_uri(source):
        folder = find_in_download(download(str(source)), marker, beside)
        if folder is None:
            raise FileNotFoundError(f"{source}: no {marker} in the downloaded MLflow artifacts")
        return folder
    folder = Path(source)
    if not (folder / marker).is_file():
        raise FileNotFoundError(f"{folder}: not a policy folder (no {marker} in it)")
    return folder
