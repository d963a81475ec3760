"""Parquet tables of a play dataset: their schemas, the split rule and atomic writes.

steps.parquet     one row per recorded step, in episode order
    episode_index int32, frame_index int32, timestamp float64,
    state  fixed_size_list<float32>[S], action fixed_size_list<float32>[A],
    <camera>_video string: the step's frame is frame `frame_index` of this MP4,
    relative to the raw dataset root
episodes.parquet  one row per episode
    episode_index, episode_name, first_row (into steps), length, split, source,
    env_id, seed, fps, mode, mode_name, score, metadata_json

Fixed-size list columns load straight into [rows, dim] NumPy arrays without copying.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

TRAIN, VALIDATION = "train", "validation"


def assign_split(episode_name: str, validation_fraction: float, split_seed: int = 0) -> str:
    """Deterministic split from a hash of the episode's name: stable when episodes are added."""
    digest = hashlib.sha256(f"{split_seed}:{episode_name}".encode()).digest()
    u = int.from_bytes(digest[:8], "little") / 2**64
    return VALIDATION if u < validation_fraction else TRAIN


def fixed_size_list(array: np.ndarray) -> pa.FixedSizeListArray:
    """A [rows, dim] float32 array as an Arrow fixed-size list column (zero copy)."""
    array = np.ascontiguousarray(array, dtype=np.float32)
    return pa.FixedSizeListArray.from_arrays(pa.array(array.reshape(-1)), array.shape[1])


def column_to_numpy(table: pa.Table, name: str) -> np.ndarray:
    """A fixed-size list column back as a [rows, dim] NumPy array."""
    column = table.column(name).combine_chunks()
    dim = column.type.list_size
    return column.flatten().to_numpy(zero_copy_only=False).reshape(-1, dim)


def write_table_atomic(
    table: pa.Table, path: str | Path, row_group_size: int | None = None, compression: str = "zstd"
) -> None:
    """Write to a hidden temporary file beside `path`, then rename: readers never see half a file."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".tmp-{os.getpid()}-{path.name}")
    try:
        pq.write_table(table, tmp, row_group_size=row_group_size, compression=compression)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def read_table(path: str | Path, columns: list[str] | None = None) -> pa.Table:
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: Parquet table does not exist (run the ingest pipeline)")
    try:
        return pq.read_table(path, columns=columns)
    except (pa.ArrowInvalid, OSError) as err:
        raise ValueError(f"{path}: not a readable Parquet file ({err})") from err
