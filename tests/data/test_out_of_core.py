"""Play data larger than memory: the steps table read back from row-group shards, features
read through a memory map and feature maps read in place give the sampler the same batches
as the same data held in memory."""

import dataclasses
import gc

import numpy as np
import pyarrow as pa
import torch

from cbet_pipeline.data.tables import (
    PlayTables,
    fixed_size_list,
    read_mapped_table,
    read_play_tables,
    write_mapped_table,
    write_play_tables,
)
from cbet_pipeline.data.windows import gather_rows
from cbet_pipeline.encoders.features import (
    FeatureMaps,
    VisualObservationConfig,
    embedding_column,
    observation_matrix,
    observation_rows,
)
from cbet_pipeline.models.training_data import build_training_data
from tests.models.test_windows_and_bins import make_tables

CAMERAS = ("overhead", "front")
CONFIG = VisualObservationConfig(cameras=CAMERAS, proprio_indices=(2, 3), proprio_repeat=3, map_stage=None)


def features_table(steps: pa.Table) -> pa.Table:
    rng = np.random.default_rng(1)
    n = steps.num_rows
    return pa.table({
        "episode_index": steps.column("episode_index"),
        "frame_index": pa.array(np.concatenate([np.arange(k) for k in (20, 15, 30, 12)]).astype(np.int32)),
        **{embedding_column(c): fixed_size_list(rng.normal(size=(n, 6))) for c in CAMERAS},
        "proprio": fixed_size_list(rng.normal(size=(n, 4))),
    })  # fmt: skip


def batches(data, n=4, batch_size=8):
    generator = torch.Generator().manual_seed(3)
    out = []
    for _ in range(n):
        idx = torch.randint(len(data.train), (batch_size,), generator=generator)
        out.append(data.train.batch(idx, generator))
    out.extend(data.validation.epoch(batch_size, generator, shuffle=False))
    return out


def assert_same_batches(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b):
        for name in ("obs", "goal", "actions", "action_bins", "start", "goal_start"):
            assert torch.equal(getattr(x, name), getattr(y, name)), name
        for field in ("obs_maps", "goal_maps"):
            mx, my = getattr(x, field), getattr(y, field)
            assert (mx is None) == (my is None)
            for camera in mx or {}:
                assert torch.equal(mx[camera], my[camera]), (field, camera)


def test_the_sampler_reads_sharded_mapped_and_in_place_data_as_it_reads_memory(tmp_path):
    steps, episodes = make_tables()
    frame_index = pa.array(np.concatenate([np.arange(k) for k in (20, 15, 30, 12)]).astype(np.int32))
    steps = steps.append_column("frame_index", frame_index)
    episodes = episodes.append_column("episode_name", pa.array([f"e{i}" for i in range(4)]))
    centers = np.array([[0.0, 0.0], [1.0, 1.0], [-1.0, 0.5]], np.float32)

    # states: the steps table as 7 shards of 11 rows, read back
    write_play_tables(PlayTables(steps, episodes), tmp_path / "tables", row_group_size=11)
    sharded = read_play_tables(tmp_path / "tables")
    assert len(list((tmp_path / "tables/steps.parquet").iterdir())) == 7
    in_memory = build_training_data(steps, episodes, centers, window=3, goal_length=2, obs_keep=[0, 2, 3])
    from_shards = build_training_data(sharded.steps, sharded.episodes, centers, window=3, goal_length=2,
                                      obs_keep=[0, 2, 3])  # fmt: skip
    assert_same_batches(batches(in_memory), batches(from_shards))

    # visual features: a memory-mapped Arrow file, observations assembled per batch
    write_mapped_table(features_table(steps), tmp_path / "features.arrow")
    gc.collect()  # Arrow's allocation counter is the process's: no earlier test's garbage freed in between
    gc.disable()
    try:
        heap = pa.total_allocated_bytes()
        mapped = read_mapped_table(tmp_path / "features.arrow")
        rows = observation_rows(mapped, steps, CONFIG)
        # the columns are views of the mapped file: no decoding, no copy
        assert pa.total_allocated_bytes() == heap
    finally:
        gc.enable()
    matrix = observation_matrix(features_table(steps), steps, CONFIG)
    assert rows.shape == matrix.shape == (steps.num_rows, 2 * 6 + 4 * 3)
    # a comparison's id covers its observations: the same rows the same digest, however chunked;
    # another weighting of proprio, or other values, another digest
    assert (
        rows.digest()
        == observation_rows(features_table(steps), steps, CONFIG).digest()
        == rows.digest(chunk_rows=7)
    )
    assert (
        rows.digest()
        != observation_rows(mapped, steps, dataclasses.replace(CONFIG, proprio_repeat=1)).digest()
    )
    other = features_table(steps)
    proprio = np.asarray(other.column("proprio").combine_chunks().flatten()).reshape(-1, 4).copy()
    proprio[5, 0] += 1e-3  # one number of one row
    other = other.set_column(other.column_names.index("proprio"), "proprio", fixed_size_list(proprio))
    assert rows.digest() != observation_rows(other, steps, CONFIG).digest()

    # feature maps: read-only memory maps gathered in place, against the same maps in memory
    maps = {
        c: np.random.default_rng(2).normal(size=(steps.num_rows, 2, 3, 3)).astype(np.float16) for c in CAMERAS
    }
    index = np.stack([steps.column("episode_index").to_numpy(), frame_index.to_numpy()], axis=1).astype(
        np.int64
    )
    FeatureMaps(None, maps, index).save(tmp_path / "maps")
    loaded = FeatureMaps.load(tmp_path / "maps")
    assert all(isinstance(m, np.memmap) for m in loaded.maps.values())

    def data(observations, feature_maps):
        return build_training_data(steps, episodes, centers, window=3, goal_length=2, goal_keep=[1, 5, 20],
                                   observations=observations, maps=feature_maps)  # fmt: skip

    memory, out_of_core = data(matrix, maps), data(rows, loaded.maps)
    assert out_of_core.train.obs is None and out_of_core.train.source is rows  # nothing copied out
    np.testing.assert_array_equal(memory.normalizer.mean, out_of_core.normalizer.mean)
    np.testing.assert_array_equal(memory.normalizer.std, out_of_core.normalizer.std)
    assert memory.fingerprint == out_of_core.fingerprint
    assert_same_batches(batches(memory), batches(out_of_core))


def test_a_damaged_mapped_table_is_refused_by_name(tmp_path):
    path = tmp_path / "step_features.arrow"
    path.write_bytes(b"ARROW1\x00\x00 not really")
    try:
        read_mapped_table(path)
    except ValueError as err:
        assert str(path) in str(err) and "not a readable Arrow IPC file" in str(err)
    else:
        raise AssertionError("a damaged Arrow file was read")


def test_rows_gathered_sorted_by_threads_from_a_memory_map_are_the_rows_asked_for(tmp_path):
    array = np.lib.format.open_memmap(tmp_path / "maps.npy", "w+", np.float16, (5000, 3, 2))
    array[:] = np.random.default_rng(0).normal(size=array.shape)
    array.flush()
    mapped = np.load(tmp_path / "maps.npy", mmap_mode="r")
    for rows in (
        np.random.default_rng(1).integers(0, 5000, 3000),  # unsorted, with repeats, by 8 threads
        np.repeat(np.arange(40, 20, -1), 10),
    ):  # many rows, few of them distinct: one reader
        np.testing.assert_array_equal(gather_rows(mapped, rows), np.asarray(array)[rows])
