"""What a recorded episode's metadata.json must hold (docs/recording-format.md): the file names,
the errors, and one rule per field, checked by `validate_metadata` for the writer and the
reader alike, so a bad field is named the same way whoever finds it."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cbet_pipeline.configs import is_finite_number, is_int, is_number

SCHEMA_VERSION = "1.0"
SUPPORTED_SCHEMA_VERSIONS = ("1.0",)
METADATA_FILE = "metadata.json"
STREAMS_FILE = "streams.npz"
STREAM_NAMES = ("timestamp", "state", "action")


class RecordingError(ValueError):
    """A raw episode that fails validation; the message names the episode and the problem."""

    def __init__(self, episode_dir: str | Path, problem: str):
        self.episode_dir = Path(episode_dir)
        self.problem = problem
        super().__init__(f"episode {self.episode_dir}: {problem}")


class DatasetFileError(RecordingError):
    """A file or folder of a dataset (not one episode) that fails validation: the message
    names the file and the problem."""

    def __init__(self, path: str | Path, problem: str):
        super().__init__(path, problem)
        self.args = (f"{self.episode_dir}: {problem}",)


# --------------------------------------------------------------------------- metadata schema

MAX_NUM_STEPS = 10**8  # about 4 months of steps at 10 Hz: anything larger is a corrupt field
MAX_FRAME_SIDE = 16384
MAX_METADATA_BYTES = 16 * 2**20
INT32_RANGE = (-(2**31), 2**31 - 1)
INT64_RANGE = (-(2**63), 2**63 - 1)


def _int_between(low: int, high: int) -> Callable[[Any], bool]:
    return lambda value: is_int(value) and low <= value <= high


def _is_positive_finite(value: Any) -> bool:
    return is_finite_number(value) and value > 0


def _is_str(value: Any) -> bool:
    return isinstance(value, str)


def _is_name(value: Any) -> bool:
    return isinstance(value, str) and value.strip() != ""


def _is_str_list(value: Any) -> bool:
    return isinstance(value, list) and all(isinstance(v, str) for v in value)


def _is_file_in_folder(value: Any) -> bool:
    """A plain file name: no folders, no '..', not absolute, so it cannot point out of the episode."""
    return (
        isinstance(value, str)
        and value not in ("", ".", "..")
        and "/" not in value
        and "\\" not in value
        and "\0" not in value
    )


@dataclass(frozen=True)
class FieldRule:
    """One field of a metadata object: must it be there, may it be null, and what may it hold."""

    name: str
    accepts: Callable[[Any], bool]
    expected: str  # what `accepts` takes, in the words of the error message
    required: bool = False
    nullable: bool = False


METADATA_RULES = (
    FieldRule("schema_version", _is_str, 'a string such as "1.0"', required=True),
    FieldRule("env_id", _is_str, "a string", required=True),
    FieldRule("fps", _is_positive_finite, "a positive finite number", required=True),
    FieldRule("seed", _int_between(*INT64_RANGE), "a 64-bit int or null", required=True, nullable=True),
    FieldRule(
        "num_steps", _int_between(1, MAX_NUM_STEPS), f"an int from 1 to {MAX_NUM_STEPS}", required=True
    ),
    FieldRule("cameras", lambda v: isinstance(v, list), "a list of camera objects", required=True),
    FieldRule("source", _is_str, "a string"),
    FieldRule("state_names", _is_str_list, "a list of strings or null", nullable=True),
    FieldRule("action_names", _is_str_list, "a list of strings or null", nullable=True),
    FieldRule("created_unix", is_number, "a number or null", nullable=True),
    FieldRule("extra", lambda v: isinstance(v, dict), "an object or null", nullable=True),
)
REQUIRED_METADATA = tuple(rule.name for rule in METADATA_RULES if rule.required)
CAMERA_RULES = (
    FieldRule("name", _is_name, "a non-empty string", required=True),
    FieldRule("width", _int_between(1, MAX_FRAME_SIDE), f"an int from 1 to {MAX_FRAME_SIDE}", required=True),
    FieldRule("height", _int_between(1, MAX_FRAME_SIDE), f"an int from 1 to {MAX_FRAME_SIDE}", required=True),
    FieldRule(
        "file",
        _is_file_in_folder,
        "a file name in the episode folder (no folders, no '..', not absolute)",
        required=True,
    ),
    FieldRule("codec", _is_str, "a string"),
    FieldRule("lossless", lambda v: isinstance(v, bool), "true or false"),
    FieldRule(
        "metres_per_pixel", lambda v: is_number(v) and v > 0, "a positive number or null", nullable=True
    ),
)
EXTRA_RULES = (  # the extras that the episodes table reads; anything else in `extra` is free
    FieldRule("mode", _int_between(*INT32_RANGE), "a 32-bit int"),
    FieldRule("mode_name", _is_str, "a string"),
    FieldRule("outcome", lambda v: isinstance(v, dict), "an object"),
)
OUTCOME_RULES = (FieldRule("score", is_number, "a number or null", nullable=True),)

_JSON_TYPE_NAMES = {str: "string", int: "int", float: "float", bool: "bool", list: "array", dict: "object"}


def _describe(value: Any) -> str:
    """A value as an error message shows it: a short repr and its JSON type."""
    text = "null" if value is None else repr(value)
    if len(text) > 40:
        text = text[:37] + "..."
    kind = "null" if value is None else _JSON_TYPE_NAMES.get(type(value), type(value).__name__)
    return f"{text} ({kind})"


def _check_fields(
    episode_dir: Path, record: dict[str, Any], rules: tuple[FieldRule, ...], prefix: str = ""
) -> None:
    """Raise RecordingError naming the first field of `record` that breaks its rule."""
    missing = [prefix + rule.name for rule in rules if rule.required and rule.name not in record]
    if missing:
        raise RecordingError(episode_dir, f"{METADATA_FILE} lacks required fields {missing}")
    for rule in rules:
        if rule.name not in record or (record[rule.name] is None and rule.nullable):
            continue
        if not rule.accepts(record[rule.name]):
            raise RecordingError(
                episode_dir,
                f"{METADATA_FILE} field '{prefix}{rule.name}' must be {rule.expected}, "
                f"got {_describe(record[rule.name])}",
            )


def validate_metadata(episode_dir: str | Path, metadata: Any) -> dict[str, Any]:
    """Check a parsed metadata.json field by field against the schema (docs/recording-format.md).

    Wrong types surface here, with the episode and the field named, instead of as a bare
    TypeError deep in the table builder. Unknown top-level fields are allowed.
    """
    episode_dir = Path(episode_dir)
    if not isinstance(metadata, dict):
        raise RecordingError(
            episode_dir, f"{METADATA_FILE} must hold a JSON object, got {_describe(metadata)}"
        )
    _check_fields(episode_dir, metadata, METADATA_RULES)
    if metadata["schema_version"] not in SUPPORTED_SCHEMA_VERSIONS:
        raise RecordingError(
            episode_dir,
            f"unsupported schema_version {metadata['schema_version']!r} "
            f"(this reader supports {list(SUPPORTED_SCHEMA_VERSIONS)})",
        )
    seen: set[str] = set()
    for i, camera in enumerate(metadata["cameras"]):
        if not isinstance(camera, dict):
            raise RecordingError(
                episode_dir,
                f"{METADATA_FILE} field 'cameras[{i}]' must be a camera object, got {_describe(camera)}",
            )
        _check_fields(episode_dir, camera, CAMERA_RULES, prefix=f"cameras[{i}].")
        if camera["name"] in seen:
            raise RecordingError(
                episode_dir, f"{METADATA_FILE} lists camera {camera['name']!r} twice (duplicate name)"
            )
        seen.add(camera["name"])
    extra = metadata.get("extra") or {}
    _check_fields(episode_dir, extra, EXTRA_RULES, prefix="extra.")
    if "outcome" in extra:
        _check_fields(episode_dir, extra["outcome"], OUTCOME_RULES, prefix="extra.outcome.")
    return metadata
