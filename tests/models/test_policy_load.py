"""A policy folder is checked when it is loaded: a damaged config.json or model.pt fails at
`Policy.load` with one ValueError naming the file and the field, not at the first `act`;
and a local folder is loaded as it is, never searched beneath."""

from __future__ import annotations

import json
import math
import re
import shutil
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import torch

from cbet_pipeline.data.windows import Normalizer
from cbet_pipeline.models.cbet import CBeT, CBeTConfig
from cbet_pipeline.models.gcbc import GCBC, GCBCConfig
from cbet_pipeline.policy import Policy, VisualPolicy, load_policy

OBS_DIM, ACTION_DIM, N_BINS = 4, 2, 3


def tiny_policy(architecture: str = "cbet", n_embd: int = 8, seed: int = 0) -> Policy:
    """An untrained but complete policy: random weights, a real normaliser and bin centres."""
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    if architecture == "cbet":
        model = CBeT(CBeTConfig(obs_dim=OBS_DIM, action_dim=ACTION_DIM, n_bins=N_BINS, window=2, goal_length=1,
                                n_layer=1, n_head=1, n_embd=n_embd, obs_keep=[0, 1, 2], goal_keep=[0, 1]))  # fmt: skip
    else:
        model = GCBC(GCBCConfig(obs_dim=OBS_DIM, action_dim=ACTION_DIM, hidden=8, n_layer=1))
    normalizer = Normalizer(
        rng.normal(size=OBS_DIM).astype(np.float32), rng.uniform(0.5, 2, OBS_DIM).astype(np.float32)
    )
    return Policy(model, normalizer, rng.normal(size=(N_BINS, ACTION_DIM)).astype(np.float32), seed=seed)


@pytest.fixture(scope="module")
def saved_policy(tmp_path_factory) -> Path:
    return tiny_policy().save(tmp_path_factory.mktemp("policy") / "cbet")


@pytest.fixture
def policy_dir(saved_policy: Path, tmp_path: Path) -> Path:
    """A fresh copy of the saved policy, free to damage."""
    return Path(shutil.copytree(saved_policy, tmp_path / "cbet"))


def edit_config(policy_dir: Path, edit: Callable[[dict], None]) -> None:
    path = policy_dir / "config.json"
    payload = json.loads(path.read_text())
    edit(payload)
    path.write_text(json.dumps(payload))  # NaN and Infinity are written as JSON allows Python to read back


def set_in(*keys_and_value):
    """An edit that sets payload[k1][k2]... = value (a callable value gets the old one)."""
    *keys, value = keys_and_value

    def edit(payload: dict) -> None:
        node = payload
        for key in keys[:-1]:
            node = node[key]
        node[keys[-1]] = value(node[keys[-1]]) if callable(value) else value

    return edit


def delete(key: str):
    return lambda payload: payload.pop(key)


DAMAGED_CONFIGS = {
    # name: (edit, the field the message must name)
    "mean_too_short": (set_in("normalizer", "mean", lambda m: m[:-1]), "normalizer.mean"),
    "std_too_long": (set_in("normalizer", "std", lambda s: s + [1.0]), "normalizer.std"),
    "zero_std": (set_in("normalizer", "std", lambda s: [0.0] + s[1:]), "normalizer.std"),
    "negative_std": (set_in("normalizer", "std", lambda s: s[:-1] + [-1.0]), "normalizer.std"),
    "nan_std": (set_in("normalizer", "std", lambda s: [math.nan] + s[1:]), "normalizer.std"),
    "infinite_mean": (set_in("normalizer", "mean", lambda m: [math.inf] + m[1:]), "normalizer.mean"),
    "missing_normalizer": (delete("normalizer"), "normalizer"),
    "missing_model": (delete("model"), "model"),
    "missing_bin_centers": (delete("bin_centers"), "bin_centers"),
    "too_few_bin_centers": (set_in("bin_centers", lambda c: c[:-1]), "bin_centers"),
    "bin_centers_of_wrong_width": (
        set_in("bin_centers", lambda c: [row + [0.0] for row in c]),
        "bin_centers",
    ),
    "nan_bin_center": (set_in("bin_centers", lambda c: [[math.nan, 0.0]] + c[1:]), "bin_centers"),
    "obs_keep_past_obs_dim": (set_in("model", "obs_keep", [0, OBS_DIM]), "obs_keep"),
    "negative_obs_keep": (set_in("model", "obs_keep", [0, -1]), "obs_keep"),
    "repeated_goal_keep": (set_in("model", "goal_keep", [1, 1]), "goal_keep"),
    "fractional_goal_keep": (set_in("model", "goal_keep", [0, 1.5]), "goal_keep"),
    "unknown_top_level_field": (set_in("temprature", 0.5), "temprature"),
    "unknown_model_field": (set_in("model", "n_embed", 8), "n_embed"),
    "obs_dim_as_text": (set_in("model", "obs_dim", "4"), "obs_dim"),
    "negative_temperature": (set_in("temperature", -1.0), "temperature"),
    "nan_temperature": (set_in("temperature", math.nan), "temperature"),
    "temperature_as_text": (set_in("temperature", "hot"), "temperature"),
}


@pytest.mark.parametrize("case", sorted(DAMAGED_CONFIGS))
def test_a_damaged_config_fails_at_load_naming_file_and_field(policy_dir: Path, case: str):
    edit, field = DAMAGED_CONFIGS[case]
    edit_config(policy_dir, edit)
    with pytest.raises(ValueError) as err:
        Policy.load(policy_dir)
    message = str(err.value)
    assert str(policy_dir / "config.json") in message and field in message, message


def test_weights_of_another_model_fail_at_load_naming_model_pt(policy_dir: Path, tmp_path: Path):
    other = tiny_policy(n_embd=16).save(tmp_path / "wider")
    shutil.copy(other / "model.pt", policy_dir / "model.pt")
    with pytest.raises(ValueError, match=r"model\.pt.*wrong shape"):
        Policy.load(policy_dir)


def test_weights_with_a_missing_tensor_fail_at_load_naming_model_pt(policy_dir: Path):
    state = torch.load(policy_dir / "model.pt", weights_only=True)
    state.pop("head.bias")
    torch.save(state, policy_dir / "model.pt")
    with pytest.raises(ValueError, match=r"model\.pt.*missing head\.bias"):
        Policy.load(policy_dir)


def test_a_local_folder_is_not_searched_beneath(saved_policy: Path, tmp_path: Path):
    parent = tmp_path / "models"
    shutil.copytree(saved_policy, parent / "somewhere" / "cbet")
    for load in (Policy.load, load_policy):
        with pytest.raises(FileNotFoundError, match=f"^{re.escape(str(parent))}: .*config.json"):
            load(parent)
    (parent / "somewhere" / "visual_policy.json").write_text(json.dumps({"format_version": 1}))
    shutil.copytree(saved_policy, parent / "somewhere" / "policy")
    with pytest.raises(FileNotFoundError, match=f"^{re.escape(str(parent))}: .*visual_policy.json"):
        VisualPolicy.load(parent)


def test_an_mlflow_download_is_still_searched_for_the_policy(saved_policy: Path, tmp_path: Path):
    shutil.copytree(saved_policy, tmp_path / "model" / "artifacts" / "cbet")  # the layout of a logged model
    for load in (Policy.load, load_policy):
        assert isinstance(load(f"file://{tmp_path / 'model'}"), Policy)


@pytest.mark.parametrize("architecture", ["cbet", "gcbc"])
def test_a_valid_folder_loads_and_acts_identically(architecture: str, tmp_path: Path):
    policy = tiny_policy(architecture)
    loaded = Policy.load(policy.save(tmp_path / architecture), seed=3)
    assert loaded.config == policy.config and loaded.temperature == policy.temperature
    np.testing.assert_array_equal(loaded.normalizer.std, policy.normalizer.std)
    rng = np.random.default_rng(1)
    obs = rng.normal(size=(4, 5, OBS_DIM)).astype(np.float32)
    goals = rng.normal(size=(5, policy.goal_length, OBS_DIM)).astype(np.float32)
    policy.seed(3)
    for p in (policy, loaded):
        p.reset(5)
    for t in range(4):
        np.testing.assert_array_equal(loaded.act_batch(obs[t], goals), policy.act_batch(obs[t], goals))


def _peak_rss_mb_of(code: str) -> tuple[float, str]:
    """Run `code` in a fresh interpreter; its peak resident memory (MB) and its last line."""
    import subprocess
    import sys

    script = f"import resource\n{code}\nprint(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)"
    out = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=120, check=True
    ).stdout
    *lines, peak = out.strip().splitlines()
    return float(peak), lines[-1] if lines else ""


def _zeros_bomb(policy_dir: Path) -> None:
    """model.pt with one tensor of 3 GiB of zeros, deflated to a few MB."""
    import zipfile

    path = policy_dir / "model.pt"
    with zipfile.ZipFile(path) as source:
        entries = {i.filename: source.read(i) for i in source.infolist()}
    data = next(n for n in entries if "/data/" in n)
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED, compresslevel=1) as bomb:
        for name, payload in entries.items():
            if name != data:
                bomb.writestr(name, payload)
        with bomb.open(data, "w", force_zip64=True) as f:
            block = bytes(2**24)
            for _ in range(3 * 2**30 // len(block)):
                f.write(block)


HOSTILE_SIZES = {
    # name: (damage, what the message says)
    "n_layer_1e6": (lambda d: edit_config(d, set_in("model", "n_layer", 10**6)), "parameters"),
    "window_2e6": (lambda d: edit_config(d, set_in("model", "window", 2 * 10**6)), "parameters"),
    "compressed_zeros": (_zeros_bomb, "bytes of tensors (uncompressed)"),
    "nested_200000_deep": (
        lambda d: (d / "config.json").write_text("[" * 200_000 + "]" * 200_000),
        "nested too deep",
    ),
    "not_utf8": (
        lambda d: (d / "config.json").write_bytes(b'{"model": "\xff\xfe"}'),
        "cannot read the policy config",
    ),
}


@pytest.fixture(scope="module")
def import_peak_mb() -> float:
    """The peak memory of an interpreter that imports the policy module and loads nothing."""
    return _peak_rss_mb_of("from cbet_pipeline.policy import Policy")[0]


@pytest.mark.slow
@pytest.mark.parametrize("case", sorted(HOSTILE_SIZES))
def test_hostile_sizes_are_refused_before_memory_is_spent(policy_dir: Path, case: str, import_peak_mb: float):
    damage, problem = HOSTILE_SIZES[case]
    damage(policy_dir)
    code = (f"from cbet_pipeline.policy import Policy\ntry:\n    Policy.load({str(policy_dir)!r})\n"
            "except ValueError as err:\n    print('refused:', str(err)[:300])")  # fmt: skip
    peak_mb, message = _peak_rss_mb_of(code)
    print(f"{case}: {peak_mb - import_peak_mb:+.0f} MB over the import's {import_peak_mb:.0f} MB; {message}")
    assert message.startswith("refused:") and problem in message, message
    assert str(policy_dir) in message
    assert peak_mb - import_peak_mb < 200, f"peak {peak_mb:.0f} MB, the import alone {import_peak_mb:.0f} MB"
