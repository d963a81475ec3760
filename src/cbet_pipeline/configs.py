"""Typed configs from parameter blocks: the one place YAML dicts become library dataclasses."""

from __future__ import annotations

import dataclasses
from typing import Any, TypeVar

T = TypeVar("T")


def config_from_params(cls: type[T], params: dict[str, Any], **extra: Any) -> T:
    """A config dataclass from a parameters block; YAML lists become tuples.

    Unknown keys are refused with the class and the keys named (a typo in a YAML file must
    not fall back to a default silently)."""
    if not isinstance(params, dict):
        raise TypeError(f"{cls.__name__} parameters must be a mapping, got {type(params).__name__}")
    known = {f.name for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(params) - known)
    if unknown:
        raise ValueError(f"unknown {cls.__name__} parameters {unknown}; known: {sorted(known)}")
    values = {k: tuple(v) if isinstance(v, list) else v for k, v in params.items()}
    return cls(**values, **extra)
