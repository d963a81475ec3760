"""A stage's parameters as a `kedro run` in the given Kedro environments would see them, for
studies that call the library directly instead of running a pipeline."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

DATASET = "blockpush"  # the dataset the studies measure


def _merge(base: dict[str, Any], overlay: dict[str, Any]) -> dict[str, Any]:
    """Kedro's soft merge: nested mappings merge key by key, anything else replaces."""
    out = dict(base)
    for key, value in overlay.items():
        out[key] = (
            _merge(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
        )
    return out


def stage_parameters(
    root: str | Path, stage: str, envs: Sequence[str] = (), dataset: str = DATASET
) -> dict[str, Any]:
    """`<dataset>.<stage>` from conf/base, overlaid with each environment of `envs` in turn."""
    params: dict[str, Any] = {}
    for env in ("base", *envs):
        for path in sorted((Path(root) / "conf" / env).glob("parameters*.yml")):
            overlay = (yaml.safe_load(path.read_text()) or {}).get(dataset, {}).get(stage)
            if overlay is not None:
                params = _merge(params, overlay)
    if not params:
        raise KeyError(f"no parameters {dataset}.{stage} under {Path(root) / 'conf'}")
    return params
