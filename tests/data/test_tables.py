import numpy as np
import pyarrow as pa
import pytest

from cbet_pipeline.data import IngestConfig, assign_split, ingest_recordings
from cbet_pipeline.data.tables import read_table, write_table_atomic


def test_split_is_deterministic_and_near_its_fraction():
    names = [f"episode_{i:06d}" for i in range(2000)]
    splits = [assign_split(n, 0.1) for n in names]
    assert splits == [assign_split(n, 0.1) for n in names]
    assert 0.08 < splits.count("validation") / len(names) < 0.12
    assert splits != [assign_split(n, 0.1, split_seed=1) for n in names]
    assert assign_split("episode_000000", 0.0) == "train"


def test_episodes_table_indexes_the_steps_table(synthetic_dataset):
    result = ingest_recordings(synthetic_dataset, IngestConfig(workers=1))
    eps = result.episodes
    assert eps.column("length").to_pylist() == [8, 9, 10, 11]
    assert eps.column("first_row").to_pylist() == [0, 8, 17, 27]
    ep_index = result.steps.column("episode_index").to_numpy()
    for i, (first, n) in enumerate(
        zip(eps.column("first_row").to_pylist(), eps.column("length").to_pylist())
    ):
        assert (ep_index[first : first + n] == i).all()
    assert result.steps.column("frame_index").to_pylist()[8:11] == [0, 1, 2]
    assert eps.column("mode").to_pylist() == [0, 1, 2, 3]
    assert set(eps.column("split").to_pylist()) <= {"train", "validation"}


def test_atomic_write_keeps_the_old_file_on_failure(tmp_path, synthetic_dataset):
    result = ingest_recordings(synthetic_dataset, IngestConfig(workers=1))
    path = tmp_path / "steps.parquet"
    write_table_atomic(result.steps, path)
    before = path.read_bytes()
    with pytest.raises(pa.ArrowException):  # unknown codec
        write_table_atomic(result.steps, path, compression="no-such-codec")
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".tmp")] == []
    assert read_table(path).num_rows == int(np.sum([8, 9, 10, 11]))


def test_unreadable_parquet_names_the_file(tmp_path):
    bad = tmp_path / "steps.parquet"
    bad.write_bytes(b"PAR1 nope")
    with pytest.raises(ValueError, match="steps.parquet"):
        read_table(bad)
    with pytest.raises(FileNotFoundError, match="ingest"):
        read_table(tmp_path / "missing.parquet")
