"""Parquet tables of a play dataset: their schemas, the split rule and atomic writes.

Ingest publishes steps.parquet, episodes.parquet and ingest_report.json as one unit (a
folder with a manifest, swapped in at once: `write_play_tables` / `read_play_tables`).

steps.parquet/    a Parquet dataset (any Parquet reader opens the folder): shards
    part-00000.parquet, ... of one row group each (`row_group_size` rows), so that a reader
    can fetch a slice of rows or a few columns without the rest, and a table far larger
    than memory is written and checked one shard at a time. One row per recorded step,
    in episode order:
    episode_index int32, frame_index int32, timestamp float64,
    state  fixed_size_list<float32>[S], action fixed_size_list<float32>[A],
    <camera>_video string: the step's frame is frame `frame_index` of this MP4,
    relative to the raw dataset root; <camera>_frame int32, where one MP4 holds several
    episodes (LeRobot v3 imports): the frame's number in the file instead
episodes.parquet  one row per episode
    episode_index, episode_name, first_row (into steps), length, split, source,
    env_id, seed, fps, mode, mode_name, score, tasks_attempted, tasks_completed
    (list<string>, in order; empty where the recorder names no tasks), label
    (fixed_size_list<float32>[L], only where the recorder writes one), metadata_json

Fixed-size list columns load straight into [rows, dim] NumPy arrays without copying.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import os
import re
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from cbet_pipeline.files import OperationHook, recover_directory, staged_directory, staged_file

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
    column = table.column(name)
    # one chunk (a memory-mapped Arrow file): a view of it, never a copy (combine_chunks copies)
    column = column.chunk(0) if column.num_chunks == 1 else column.combine_chunks()
    dim = column.type.list_size
    return column.flatten().to_numpy(zero_copy_only=False).reshape(-1, dim)


def column_width(table: pa.Table, name: str) -> int:
    """The size of a fixed-size list column (a state or action's dimensions)."""
    return int(table.schema.field(name).type.list_size)


def mode_labels(modes: np.ndarray, label_dim: int) -> np.ndarray:
    """One-hot labels [N, label_dim] of play-metadata modes; an unknown mode (-1) is all zeros."""
    modes = np.asarray(modes, np.int64)
    if (modes >= label_dim).any():
        raise ValueError(f"mode {int(modes.max())} does not fit in {label_dim} labels")
    out = np.zeros((len(modes), label_dim), np.float32)
    known = modes >= 0
    out[np.flatnonzero(known), modes[known]] = 1.0
    return out


def write_table_atomic(
    table: pa.Table, path: str | Path, row_group_size: int | None = None, compression: str = "zstd"
) -> None:
    """Write to a hidden temporary file beside `path`, then rename: readers never see half a file."""
    with staged_file(path) as tmp:
        pq.write_table(table, tmp, row_group_size=row_group_size, compression=compression)


def read_table(path: str | Path, columns: list[str] | None = None) -> pa.Table:
    """A Parquet file, or a folder of Parquet shards (a dataset) as one table."""
    path = Path(path)
    if not (path.is_file() or path.is_dir()):
        raise FileNotFoundError(f"{path}: Parquet table does not exist (run the ingest pipeline)")
    try:
        return pq.read_table(path, columns=columns)
    except (pa.ArrowInvalid, OSError) as err:
        raise ValueError(f"{path}: not a readable Parquet file ({err})") from err


def write_mapped_table(table: pa.Table, path: str | Path) -> None:
    """An uncompressed Arrow IPC file of one record batch, written atomically: the layout
    `read_mapped_table` maps into memory as it is (Parquet pages must be decoded into RAM)."""
    with staged_file(path) as tmp, pa.OSFile(str(tmp), "wb") as sink:
        with pa.ipc.new_file(sink, table.schema) as writer:
            writer.write_table(table.combine_chunks())


def read_mapped_table(path: str | Path) -> pa.Table:
    """An Arrow IPC file as a table whose columns are views of the memory-mapped file: rows
    cost page cache when they are read, not heap when the table is opened, so a features
    table larger than memory trains (the layout Hugging Face datasets keep their Arrow in)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"{path}: Arrow table does not exist (run the pipeline that writes it)")
    try:
        return pa.ipc.open_file(pa.memory_map(str(path), "r")).read_all()
    except (pa.ArrowInvalid, OSError) as err:
        raise ValueError(f"{path}: not a readable Arrow IPC file ({err})") from err


# ------------------------------------------------------------------ the published pair
PLAY_TABLES_FORMAT = "cbet-play-tables"
PLAY_TABLES_VERSION = 2  # 1: steps.parquet was one file
DEFAULT_SHARD_ROWS = 65536
STEPS_FILE, EPISODES_FILE, REPORT_FILE, MANIFEST_FILE = (
    "steps.parquet", "episodes.parquet", "ingest_report.json", "manifest.json",
)  # fmt: skip


class PlayTablesError(ValueError):
    """A play-tables folder that is incomplete, mixed or corrupt; the message names the file."""


@dataclass
class PlayTables:
    """What ingest publishes as one unit: the steps and episodes tables and the ingest report.

    The folder holds the three files and a manifest (sizes and SHA-256 of each) written
    last; readers check it, so a table copied in by hand or left from another run is refused
    instead of silently paired with the wrong partner."""

    steps: pa.Table
    episodes: pa.Table
    report: dict = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_table_pair(self.steps, self.episodes)


def check_table_pair(steps: pa.Table, episodes: pa.Table, where: str = "play tables") -> None:
    """The episodes table's `first_row`/`length` tile the steps table, in order."""
    for name, table, columns in (
        (STEPS_FILE, steps, ("episode_index", "frame_index", "state", "action")),
        (EPISODES_FILE, episodes, ("episode_index", "episode_name", "first_row", "length", "split")),
    ):
        missing = [c for c in columns if c not in table.column_names]
        if missing:
            raise PlayTablesError(f"{where}: {name} lacks columns {missing}")
    first = episodes.column("first_row").to_numpy().astype(np.int64)
    length = episodes.column("length").to_numpy().astype(np.int64)
    expected_first = np.concatenate([[0], np.cumsum(length)[:-1]]) if len(length) else first
    if int(length.sum()) != steps.num_rows or not np.array_equal(first, expected_first):
        raise PlayTablesError(
            f"{where}: {EPISODES_FILE} describes {int(length.sum())} steps in {len(length)} episodes but "
            f"{STEPS_FILE} holds {steps.num_rows} rows: the two tables are not from the same ingest"
        )
    episode_index = steps.column("episode_index").to_numpy()
    if not np.array_equal(
        episode_index, np.repeat(np.arange(len(length), dtype=episode_index.dtype), length)
    ):
        raise PlayTablesError(f"{where}: {STEPS_FILE} episode_index does not follow {EPISODES_FILE}")


def _parquet_bytes(table: pa.Table, row_group_size: int | None, compression: str) -> bytes:
    sink = pa.BufferOutputStream()
    pq.write_table(table, sink, row_group_size=row_group_size, compression=compression)
    return sink.getvalue().to_pybytes()


_SHARD = re.compile(re.escape(STEPS_FILE) + r"/part-\d{5}\.parquet")


def shard_name(i: int) -> str:
    return f"{STEPS_FILE}/part-{i:05d}.parquet"


def steps_shards(steps: pa.Table, shard_rows: int, compression: str) -> Iterator[tuple[str, bytes]]:
    """The steps table as Parquet shards of `shard_rows` rows (one row group each), encoded one at a time."""
    if shard_rows < 1:
        raise ValueError(f"row_group_size must be >= 1, got {shard_rows}")
    for i, start in enumerate(range(0, max(steps.num_rows, 1), shard_rows)):
        yield shard_name(i), _parquet_bytes(steps.slice(start, shard_rows), None, compression)


def write_play_tables(
    tables: PlayTables,
    directory: str | Path,
    row_group_size: int | None = None,
    compression: str = "zstd",
    on_operation: OperationHook | None = None,
) -> Path:
    """Publish the tables as one unit: the steps shards, the episodes table and the report
    written into a staged folder, the manifest (size and SHA-256 of each) last, then the
    folder swapped in, so a reader sees the old set or the new set, never a mix. Each shard
    is encoded, hashed and written before the next, so memory holds one shard's bytes."""
    directory = Path(directory)
    blobs = itertools.chain(
        steps_shards(tables.steps, row_group_size or DEFAULT_SHARD_ROWS, compression),
        [(EPISODES_FILE, _parquet_bytes(tables.episodes, None, compression)),
         (REPORT_FILE, (json.dumps(tables.report, indent=2, sort_keys=True) + "\n").encode())],
    )  # fmt: skip
    files: dict[str, dict] = {}
    with staged_directory(directory, on_operation) as stage:
        (stage / STEPS_FILE).mkdir()
        for name, blob in blobs:
            _write_synced(stage / name, blob)
            files[name] = {"bytes": len(blob), "sha256": hashlib.sha256(blob).hexdigest()}
            if on_operation:
                on_operation(f"write-{name}")
        manifest = {"format": PLAY_TABLES_FORMAT, "version": PLAY_TABLES_VERSION, "steps": tables.steps.num_rows,
                    "episodes": tables.episodes.num_rows, "files": files}  # fmt: skip
        _write_synced(stage / MANIFEST_FILE, (json.dumps(manifest, indent=2, sort_keys=True) + "\n").encode())
        if on_operation:
            on_operation(f"write-{MANIFEST_FILE}")
    return directory


def _write_synced(path: Path, blob: bytes) -> None:
    with open(path, "wb") as f:
        f.write(blob)
        f.flush()
        os.fsync(f.fileno())


def _read_files(directory: Path) -> dict[str, bytes]:
    """The manifest and the files it names, all opened through one handle on the folder, so
    a swap between two reads cannot hand us files of two different publishes."""
    fd = os.open(directory, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    try:

        def read(name: str) -> bytes:
            with open(os.open(name, os.O_RDONLY, dir_fd=fd), "rb", closefd=True) as f:
                return f.read()

        manifest_bytes = read(MANIFEST_FILE)
        try:
            manifest = json.loads(manifest_bytes)
            files = manifest["files"]
        except (json.JSONDecodeError, UnicodeDecodeError, KeyError, TypeError) as err:
            raise PlayTablesError(f"{directory / MANIFEST_FILE}: not a play-tables manifest ({err})") from err
        if manifest.get("format") != PLAY_TABLES_FORMAT or manifest.get("version") != PLAY_TABLES_VERSION:
            raise PlayTablesError(
                f"{directory / MANIFEST_FILE}: format {manifest.get('format')!r} version {manifest.get('version')!r}, "
                f"this reader reads {PLAY_TABLES_FORMAT!r} version {PLAY_TABLES_VERSION}; run the ingest pipeline again"
            )
        if not isinstance(files, dict) or not any(name.startswith(f"{STEPS_FILE}/") for name in files):
            raise PlayTablesError(f"{directory / MANIFEST_FILE}: lists no {STEPS_FILE} shards")
        for name in (EPISODES_FILE, REPORT_FILE):
            if not isinstance(files.get(name), dict):
                raise PlayTablesError(f"{directory / MANIFEST_FILE}: does not list {name}")
        foreign = [n for n in files if n not in (EPISODES_FILE, REPORT_FILE) and not _SHARD.fullmatch(n)]
        if foreign:
            raise PlayTablesError(
                f"{directory / MANIFEST_FILE}: lists files that are not play tables: {foreign[:3]}"
            )
        blobs = {name: read(name) for name in sorted(files)}  # part-00000, part-00001, ... in order
    finally:
        os.close(fd)
    for name, blob in blobs.items():
        entry = files[name]
        if len(blob) != entry.get("bytes") or hashlib.sha256(blob).hexdigest() != entry.get("sha256"):
            raise PlayTablesError(
                f"{directory / name}: does not match the manifest (changed or from another ingest); run ingest again"
            )
    return blobs


def _arrow_reader(data: bytes) -> pa.BufferReader:
    """A reader over a copy of `data` in Arrow's own memory. Over the Python bytes themselves,
    an Arrow pool thread can drop the last reference after read_table returns; if that is at
    interpreter exit, taking the GIL to free the bytes aborts the process ("terminate called
    without an active exception", 1 run in 10; apache/arrow#34314)."""
    stream = pa.BufferOutputStream()
    stream.write(data)
    return pa.BufferReader(stream.getvalue())


def read_play_tables(directory: str | Path, attempts: int = 3) -> PlayTables:
    """The tables of the last complete publish in `directory`, checked against its manifest."""
    directory = Path(directory)
    recover_directory(directory)
    if not (directory / MANIFEST_FILE).is_file():
        if (directory / STEPS_FILE).exists():
            raise PlayTablesError(
                f"{directory}: tables without {MANIFEST_FILE} (written by an older version, or an ingest "
                "that did not finish); run the ingest pipeline again"
            )
        raise FileNotFoundError(f"{directory}: no play tables here (run the ingest pipeline)")
    for attempt in range(attempts):
        try:
            blobs = _read_files(directory)
            break
        except FileNotFoundError as err:
            if attempt == attempts - 1:  # not a swap under us: the manifest names a file that is gone
                raise PlayTablesError(f"{directory / str(err.filename)}: listed in {MANIFEST_FILE} but missing; "
                                      "run the ingest pipeline again") from err  # fmt: skip
    try:
        shards = [pq.read_table(_arrow_reader(b)) for n, b in blobs.items() if n.startswith(f"{STEPS_FILE}/")]
        steps = pa.concat_tables(shards) if len(shards) > 1 else shards[0]
        episodes = pq.read_table(_arrow_reader(blobs[EPISODES_FILE]))
        report = json.loads(blobs[REPORT_FILE])
    except (pa.ArrowInvalid, OSError, json.JSONDecodeError) as err:
        raise PlayTablesError(f"{directory}: cannot parse the play tables ({err})") from err
    try:
        return PlayTables(steps, episodes, report)  # checks the pair once, in __post_init__
    except PlayTablesError as err:
        raise PlayTablesError(f"{directory}: {err}") from err
