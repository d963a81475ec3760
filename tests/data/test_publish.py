"""Ingest's tables are published as one unit: a writer killed after any of its file-system
operations leaves readers the old tables or the new ones, never a mix."""

import os
import subprocess
import sys
import textwrap

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from cbet_pipeline.data.tables import (
    STEPS_FILE,
    PlayTables,
    PlayTablesError,
    fixed_size_list,
    read_play_tables,
    read_table,
    shard_name,
    write_play_tables,
)
from tests.conftest import PROJECT_ROOT


def play_tables(lengths: list[int], tag: str) -> PlayTables:
    """Tables of len(lengths) episodes; `tag` marks which publish they came from."""
    n = sum(lengths)
    first = np.concatenate([[0], np.cumsum(lengths)[:-1]]).astype(np.int64)
    steps = pa.table({
        "episode_index": pa.array(np.repeat(np.arange(len(lengths), dtype=np.int32), lengths)),
        "frame_index": pa.array(np.concatenate([np.arange(k, dtype=np.int32) for k in lengths])),
        "state": fixed_size_list(np.full((n, 3), len(lengths))),
        "action": fixed_size_list(np.zeros((n, 2))),
    })  # fmt: skip
    episodes = pa.table({
        "episode_index": pa.array(np.arange(len(lengths), dtype=np.int32)),
        "episode_name": [f"{tag}_{i}" for i in range(len(lengths))],
        "first_row": pa.array(first),
        "length": pa.array(np.asarray(lengths, np.int32)),
        "split": ["train"] * len(lengths),
    })  # fmt: skip
    return PlayTables(steps, episodes, {"publish": tag})


OLD, NEW = [3, 4], [5, 2, 6]

# The second publish of this script kills its own process (SIGKILL: no cleanup of any kind)
# right after operation number `argv[2]`; argv[3] == "rename" disables the atomic exchange.
KILLED_WRITER = """
    import os, signal, sys
    from pathlib import Path
    from cbet_pipeline import files
    from tests.data.test_publish import NEW, OLD, play_tables
    from cbet_pipeline.data.tables import write_play_tables
    directory, kill_at, mode = Path(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
    if mode == "rename":
        files.exchange_paths = lambda a, b: False
    write_play_tables(play_tables(OLD, "old"), directory)
    done = []
    def hook(name):
        done.append(name)
        print(name, flush=True)
        if len(done) == kill_at:
            os.kill(os.getpid(), signal.SIGKILL)
    write_play_tables(play_tables(NEW, "new"), directory, on_operation=hook)
"""


@pytest.mark.slow
@pytest.mark.parametrize("mode", ["exchange", "rename"])
def test_a_writer_killed_after_each_operation_leaves_old_or_new(tmp_path, mode):
    directory = tmp_path / "tables"
    script = textwrap.dedent(KILLED_WRITER)
    env = {**os.environ, "PYTHONPATH": str(PROJECT_ROOT)}
    run = [sys.executable, "-c", script, str(directory)]
    full = subprocess.run(
        [*run, "0", mode], cwd=PROJECT_ROOT, env=env, capture_output=True, text=True, check=True
    )
    operations = full.stdout.split()
    assert "write-manifest.json" in operations and len(operations) >= 7, operations
    seen = []
    for kill_at in range(1, len(operations) + 1):
        subprocess.run(["rm", "-rf", str(tmp_path)], check=True)
        proc = subprocess.run(
            [*run, str(kill_at), mode], cwd=PROJECT_ROOT, env=env, capture_output=True, text=True
        )
        assert proc.returncode == -9, proc.stderr
        tables = read_play_tables(directory)  # what any later stage would load
        lengths = tables.episodes.column("length").to_pylist()
        assert (lengths, tables.report["publish"]) in ((OLD, "old"), (NEW, "new")), operations[kill_at - 1]
        seen.append(tables.report["publish"])
        write_play_tables(play_tables(OLD, "again"), directory)  # the next run publishes normally ...
        leftovers = [p.name for p in tmp_path.iterdir() if p.name != "tables"]
        # ... and tidies up
        assert leftovers == [], f"killed after {operations[kill_at - 1]}: {leftovers} left behind"
    assert seen[0] == "old" and seen[-1] == "new"


def test_a_table_from_another_ingest_is_refused(tmp_path):
    write_play_tables(play_tables(OLD, "a"), tmp_path / "a")
    write_play_tables(play_tables(NEW, "b"), tmp_path / "b")
    shard = shard_name(0)
    (tmp_path / "a" / shard).write_bytes((tmp_path / "b" / shard).read_bytes())
    with pytest.raises(PlayTablesError, match=f"{shard}: does not match the manifest"):
        read_play_tables(tmp_path / "a")


def test_the_steps_table_is_a_parquet_dataset_of_row_group_shards(tmp_path):
    tables = play_tables([5, 2, 6, 4], "sharded")
    write_play_tables(tables, tmp_path / "t", row_group_size=4)
    shards = sorted((tmp_path / "t" / STEPS_FILE).iterdir())
    assert [p.name for p in shards] == [f"part-{i:05d}.parquet" for i in range(5)]  # 17 rows in shards of 4
    assert all(pq.ParquetFile(p).metadata.num_row_groups == 1 for p in shards)
    assert read_play_tables(tmp_path / "t").steps.equals(tables.steps)
    assert read_table(tmp_path / "t" / STEPS_FILE).equals(tables.steps)  # any Parquet reader opens the folder
    shards[2].unlink()
    with pytest.raises(PlayTablesError, match="part-00002.parquet"):
        read_play_tables(tmp_path / "t")


def test_tables_without_a_manifest_are_refused(tmp_path):
    write_play_tables(play_tables(OLD, "a"), tmp_path / "a")
    (tmp_path / "a" / "manifest.json").unlink()
    with pytest.raises(PlayTablesError, match="without manifest.json"):
        read_play_tables(tmp_path / "a")


def test_a_mismatched_pair_cannot_be_built():
    old, new = play_tables(OLD, "old"), play_tables(NEW, "new")
    with pytest.raises(PlayTablesError, match="not from the same ingest"):
        PlayTables(new.steps, old.episodes)
