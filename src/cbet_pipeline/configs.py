"""Typed configs from parameter blocks: the one place YAML dicts become library dataclasses."""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from typing import Any, TypeVar

T = TypeVar("T")


def is_int(value: object) -> bool:
    """An integer as JSON and YAML give one: 12.0 and true are not."""
    return isinstance(value, int) and not isinstance(value, bool)


def is_number(value: object) -> bool:
    """A real number, not a bool (which Python counts as an int)."""
    return isinstance(value, int | float) and not isinstance(value, bool)


def is_finite_number(value: object) -> bool:
    return is_number(value) and math.isfinite(value)


def config_from_params(cls: type[T], params: dict[str, Any], **extra: Any) -> T:
    """A config dataclass from a parameters block; YAML lists become tuples.

    Unknown keys are refused with the class and the keys named (a typo in a YAML file must
    not fall back to a default silently), and so is a value of the wrong type for its field
    (epochs "abc" or 1.5, a NaN learning rate): a dataclass does not check its annotations."""
    if not isinstance(params, dict):
        raise TypeError(f"{cls.__name__} parameters must be a mapping, got {type(params).__name__}")
    check_field_types(cls, params)
    values = {k: tuple(v) if isinstance(v, list) else v for k, v in params.items()}
    return cls(**values, **extra)


def check_field_types(cls: type, params: dict[str, Any]) -> None:
    """Refuse keys `cls` (a dataclass) lacks and values that do not fit its fields' annotations
    (int, float, bool, str, tuples and lists of them, unions with None, dicts); fields of other
    types are the class's own business. Floats must be finite."""
    known = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(params) - known)
    if unknown:
        raise ValueError(f"unknown {cls.__name__} parameters {unknown}; known: {sorted(known)}")
    hints = typing.get_type_hints(cls)
    for name, value in params.items():
        problem = _mismatch(hints.get(name, Any), value)
        if problem:
            raise ValueError(f"parameter {cls.__name__}.{name} = {value!r}: {problem}")


def _mismatch(hint: Any, value: Any) -> str | None:
    """Why `value` does not fit the annotation `hint` (None: it fits, or the hint is not checked)."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if hint is Any or isinstance(hint, TypeVar):
        return None
    if origin in (typing.Union, types.UnionType):
        problems = [_mismatch(a, value) for a in args]
        return None if None in problems else " and ".join(p for p in problems if p)
    if hint is type(None):
        return None if value is None else "expected null"
    if origin is typing.Literal:
        return None if value in args else f"expected one of {list(args)}"
    if hint is bool:
        return None if isinstance(value, bool) else "expected true or false"
    if hint is int:
        return None if is_int(value) else "expected an integer"
    if hint is float:
        if not is_number(value):
            return "expected a number"
        return None if math.isfinite(value) else "expected a finite number"
    if hint is str:
        return None if isinstance(value, str) else "expected a string"
    if origin in (tuple, list):
        if not isinstance(value, (tuple, list)):
            return "expected a list"
        items = args[:1] if origin is list or (len(args) == 2 and args[1] is Ellipsis) else args
        if origin is tuple and items is args and args and len(value) != len(args):
            return f"expected a list of {len(args)}"
        for i, item in enumerate(value):
            problem = _mismatch(items[min(i, len(items) - 1)], item) if items else None
            if problem:
                return f"item {i} ({item!r}): {problem}"
        return None
    if origin is dict or hint is dict:
        return None if isinstance(value, dict) else "expected a mapping"
    return None
