"""Kitchen play in BeT's relay-kitchen arrays, imported into the kitchen tables (real MuJoCo
recordings from the shared fixture, written out as the authors' folder lays them out)."""

from __future__ import annotations

import json
import tracemalloc
from pathlib import Path

import h5py
import minari
import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import torch
from kedro.io import DatasetError

from cbet_pipeline.data.foreign import BetArraysConfig, read_bet_arrays
from cbet_pipeline.data.foreign.lerobot import LeRobotConfig, read_lerobot, write_lerobot
from cbet_pipeline.data.foreign.minari import MinariConfig, read_minari, write_minari
from cbet_pipeline.data.ingest import IngestConfig, ingest_imported, ingest_recordings
from cbet_pipeline.data.tables import column_to_numpy
from cbet_pipeline.datasets.foreign import BetArraysDataset, LeRobotSourceDataset, MinariSourceDataset
from cbet_pipeline.envs.kitchen.env import TASKS
from cbet_pipeline.envs.kitchen.formats import velocities_from_positions
from cbet_pipeline.envs.registry import dataset_description
from cbet_pipeline.recording import RecordingError, read_episode
from tests.kitchen_minari import TASKS_TO_COMPLETE, write_franka_kitchen_minari
from tests.lerobot_reference import write_lerobot_reference

KITCHEN = dataset_description("kitchen")
NO_SPLIT = IngestConfig(validation_fraction=0.0, workers=1)


def write_bet_folder(folder: Path, episodes: list, time_first: bool, goals: np.ndarray | None = None) -> Path:
    """The episodes as BeT's arrays: the 30 observed joints + a 30-D zero goal, zero-padded."""
    folder.mkdir(parents=True)
    longest = max(len(e.state) for e in episodes)
    obs = np.zeros((len(episodes), longest, 60), np.float32)
    act = np.zeros((len(episodes), longest, 9), np.float32)
    mask = np.zeros((len(episodes), longest), np.float32)
    for i, e in enumerate(episodes):
        obs[i, : len(e.state), :30], act[i, : len(e.state)], mask[i, : len(e.state)] = (
            e.state[:, :30],
            e.action,
            1,
        )
    arrange = (lambda a: np.swapaxes(a, 0, 1)) if time_first else (lambda a: a)
    np.save(folder / "observations_seq.npy", arrange(obs))
    np.save(folder / "actions_seq.npy", arrange(act))
    np.save(folder / "existence_mask.npy", arrange(mask))
    if goals is not None:
        torch.save(torch.from_numpy(goals), folder / "onehot_goals.pth")
    return folder


@pytest.fixture(scope="module")
def recorded(kitchen_recording):
    return [read_episode(kitchen_recording / f"episode_00000{i}", load_frames=False) for i in (0, 1)]


def test_bet_arrays_import_into_the_kitchen_tables_whichever_axis_is_time(recorded, tmp_path):
    goals = np.array(
        [[float(t in ("microwave", "light switch")) for t in TASKS], [0, 0, 0, 1, 0, 0, 0]], np.float32
    )
    tables = []
    for time_first in (True, False):
        folder = write_bet_folder(tmp_path / f"bet_{time_first}", recorded, time_first, goals)
        imported = read_bet_arrays(folder, BetArraysConfig())
        result = ingest_imported(imported.mapped(KITCHEN.import_episode), NO_SPLIT)
        KITCHEN.check_recorded(column_to_numpy(result.steps, "state").shape[1], 9, str(folder))
        tables.append(result)
    a, b = tables
    assert a.steps.equals(b.steps) and a.episodes.column("length").to_pylist() == [
        len(e.state) for e in recorded
    ]
    state = column_to_numpy(a.steps, "state")
    np.testing.assert_array_equal(state[:, :30], np.concatenate([e.state[:, :30] for e in recorded]))
    np.testing.assert_array_equal(
        column_to_numpy(a.steps, "action"), np.concatenate([e.action for e in recorded])
    )
    # the tasks each episode completed, in order, read back from its joints, and the file's labels
    completed = a.episodes.column("tasks_completed").to_pylist()
    assert completed == [e.metadata["extra"]["tasks_completed"] for e in recorded] == [["microwave", "light switch"],
                                                                                      ["slide cabinet"]]  # fmt: skip
    np.testing.assert_array_equal(column_to_numpy(a.episodes, "label"), goals)
    assert a.episodes.column("source").to_pylist() == ["bet:bet_True"] * 2
    # a mask with no padding reads 1...1 along both axes: the observations' smoothness decides
    shortest = min(len(e.state) for e in recorded)
    cut = write_bet_folder(tmp_path / "bet_cut", [_cut(e, shortest) for e in recorded], time_first=True)
    assert np.load(cut / "existence_mask.npy").all()
    assert [len(e["state"]) for e in read_bet_arrays(cut).episodes] == [shortest, shortest]


def _cut(episode, steps: int):
    return type(episode)(episode.path, episode.metadata, episode.timestamp[:steps], episode.state[:steps],
                         episode.action[:steps])  # fmt: skip


def test_velocities_are_estimated_from_positions_for_the_kettle_too():
    dt, rate = 0.08, np.array([0.3, -0.2, 0.5])  # a steady turn, in rad/s about the body axes
    angle = np.linalg.norm(rate) * dt * np.arange(12)
    axis = rate / np.linalg.norm(rate)
    qpos = np.zeros((12, 30))
    qpos[:, 0] = 0.1 * np.arange(12) * dt  # a joint moving at 0.1 per second
    qpos[:, 26], qpos[:, 27:30] = np.cos(angle / 2), np.sin(angle / 2)[:, None] * axis
    qvel = velocities_from_positions(qpos, dt)
    assert qvel.shape == (12, 29)
    np.testing.assert_allclose(qvel[:, 0], 0.1, atol=1e-6)
    np.testing.assert_allclose(qvel[:, 26:29], np.tile(rate, (12, 1)), atol=1e-5)


def _pickled_observations(folder: Path) -> None:
    np.save(folder / "observations_seq.npy", np.array([{"not": "numbers"}], dtype=object), allow_pickle=True)


def _gap_in_the_mask(folder: Path) -> None:
    mask = np.load(folder / "existence_mask.npy")
    mask[0, 0] = 0  # time first: episode 0, the longest, has no first step
    np.save(folder / "existence_mask.npy", mask)


def _nan_in_an_episode(folder: Path) -> None:
    obs = np.load(folder / "observations_seq.npy")
    obs[3, 1, 12] = np.nan  # time first: step 3 of episode 1
    np.save(folder / "observations_seq.npy", obs)


class NotATensor:
    pass


def _moved_out_and_linked(relative: str):
    """`relative` moved to a folder beside the dataset and left as a symlink to it."""

    def damage(folder: Path) -> None:
        outside = folder.parent / "outside" / Path(relative).name
        outside.parent.mkdir(exist_ok=True)
        (folder / relative).rename(outside)
        (folder / relative).symlink_to(outside)

    return damage


def _header_claiming_ten_trillion_elements(folder: Path) -> None:
    with (folder / "observations_seq.npy").open("wb") as f:
        np.lib.format.write_array_header_1_0(
            f, {"descr": "<f4", "fortran_order": False, "shape": (10**7, 10**6)}
        )


@pytest.mark.parametrize(
    "damage, where, problem",
    [
        (lambda f: (f / "existence_mask.npy").unlink(), "existence_mask.npy", "missing"),
        (_pickled_observations, "observations_seq.npy", "not a plain numeric"),
        (_gap_in_the_mask, "existence_mask.npy", "along neither axis"),
        (
            lambda f: np.save(f / "actions_seq.npy", np.load(f / "actions_seq.npy")[:-2]),
            "actions_seq.npy",
            "does not match the mask",
        ),
        (_nan_in_an_episode, "episode_000001", "non-finite values (first at step 3, dim 12"),
        (
            lambda f: torch.save({"goals": NotATensor()}, f / "onehot_goals.pth"),
            "onehot_goals.pth",
            "without pickles",
        ),
        (lambda f: torch.save(torch.zeros(5, 7), f / "onehot_goals.pth"), "onehot_goals.pth", "fits neither"),
        (_moved_out_and_linked("actions_seq.npy"), "actions_seq.npy", "outside the dataset"),
        (
            _header_claiming_ten_trillion_elements,
            "observations_seq.npy",
            "the header declares shape (10000000, 1000000)",
        ),
        (
            lambda f: np.save(
                f / "observations_seq.npy", np.load(f / "observations_seq.npy").astype(np.complex64)
            ),
            "observations_seq.npy",
            "dtype complex64 is not real numbers",
        ),
        (
            lambda f: [
                np.save(f / n, np.load(f / n)[:, :0])
                for n in ("observations_seq.npy", "actions_seq.npy", "existence_mask.npy")
            ],
            "existence_mask.npy",
            "no episodes or no steps",
        ),
    ],
    ids=[
        "missing-file",
        "pickled-array",
        "mask-with-a-gap",
        "length-mismatch",
        "nan",
        "pickled-goals",
        "goals-shape",
        "symlink-out",
        "huge-header",
        "complex",
        "no-episodes",
    ],
)
def test_bad_bet_arrays_get_an_error_naming_the_file(recorded, tmp_path, damage, where, problem):
    folder = write_bet_folder(tmp_path / "bet", recorded, time_first=True)
    damage(folder)
    tracemalloc.start()  # NumPy reports its allocations to tracemalloc: the peak bounds what a hostile file costs
    try:
        with pytest.raises(RecordingError) as err:
            read_bet_arrays(folder, BetArraysConfig())
        peak_mb = tracemalloc.get_traced_memory()[1] / 2**20
    finally:
        tracemalloc.stop()
    # `pytest -s` lists each case's message (docs/formats.md)
    print(f"refused: {err.value} (peak {peak_mb:.1f} MB)")
    assert where in str(err.value) and problem in str(err.value)
    assert peak_mb < 200


def test_a_boolean_existence_mask_reads_like_a_numeric_one(recorded, tmp_path):
    folder = write_bet_folder(tmp_path / "bet", recorded, time_first=True)
    numeric = read_bet_arrays(folder, BetArraysConfig())
    np.save(folder / "existence_mask.npy", np.load(folder / "existence_mask.npy").astype(bool))
    boolean = read_bet_arrays(folder, BetArraysConfig())
    assert [len(e["state"]) for e in boolean.episodes] == [len(e["state"]) for e in numeric.episodes]


# ---------------------------------------------------------------- Minari (the real package)
def _kitchen_tables(kitchen_recording):
    return ingest_recordings(kitchen_recording, IngestConfig(validation_fraction=0.0, workers=1))


@pytest.mark.parametrize("data_format", ["hdf5", "arrow"])
def test_ours_to_minari_and_back_gives_the_same_episodes(kitchen_recording, tmp_path, data_format):
    ours = _kitchen_tables(kitchen_recording)
    config = MinariConfig(dataset_id="cbet/kitchen/play-v0", datasets_path=str(tmp_path / "minari"))
    folder = write_minari(ours.steps, ours.episodes, config, data_format=data_format)
    # no stage left
    assert folder == tmp_path / "minari/cbet/kitchen/play-v0" and not list(folder.parent.glob(".*"))
    dataset = minari.MinariDataset(folder / "data")  # minari itself reads it
    state, action = column_to_numpy(ours.steps, "state"), column_to_numpy(ours.steps, "action")
    lengths = ours.episodes.column("length").to_pylist()
    assert dataset.total_episodes == 2 and dataset.total_steps == sum(lengths) - 2
    for episode, start, n in zip(
        dataset.iterate_episodes(), ours.episodes.column("first_row").to_pylist(), lengths
    ):
        np.testing.assert_array_equal(episode.observations, state[start : start + n])
        np.testing.assert_array_equal(episode.actions, action[start : start + n - 1])
    back = ingest_imported(read_minari(config).mapped(KITCHEN.import_episode), NO_SPLIT)
    for column in ("state", "action", "timestamp", "episode_index", "frame_index"):
        assert back.steps.column(column).equals(ours.steps.column(column)), column
    for column in (
        "episode_name",
        "first_row",
        "length",
        "seed",
        "split",
        "fps",
        "env_id",
        "tasks_completed",
        "label",
    ):
        assert back.episodes.column(column).equals(ours.episodes.column(column)), column


def test_a_minari_franka_kitchen_dataset_imports_in_the_kitchen_layout(recorded, tmp_path):
    """FrankaKitchen-v1's own observation (59-D + per-task achieved and desired goals), as the
    paper's D4RL/kitchen datasets hold it, written with minari from real recorded episodes."""
    write_franka_kitchen_minari(recorded, tmp_path / "minari", "D4RL/kitchen/tiny-v2")
    config = MinariConfig(dataset_id="D4RL/kitchen/tiny-v2", datasets_path=str(tmp_path / "minari"))
    result = ingest_imported(read_minari(config).mapped(KITCHEN.import_episode), NO_SPLIT)
    state = column_to_numpy(result.steps, "state")
    np.testing.assert_array_equal(state[:, :30], np.concatenate([e.state[:, :30] for e in recorded]))
    np.testing.assert_array_equal(state[:, 60:], np.concatenate([e.state[:, 60:] for e in recorded]))
    assert result.episodes.column("seed").to_pylist() == [e.metadata["seed"] for e in recorded]
    assert result.episodes.column("tasks_completed").to_pylist() == [
        ["microwave", "light switch"],
        ["slide cabinet"],
    ]
    assert json.loads(result.episodes.column("metadata_json")[0].as_py())["extra"][
        "tasks_to_complete"
    ] == sorted(TASKS_TO_COMPLETE)
    np.testing.assert_array_equal(column_to_numpy(result.steps, "action")[len(recorded[0].state) - 1], 0.0)


def test_bad_minari_datasets_get_an_error_naming_the_file(kitchen_recording, tmp_path):
    ours = _kitchen_tables(kitchen_recording)
    config = MinariConfig(dataset_id="cbet/kitchen/play-v0", datasets_path=str(tmp_path / "minari"))
    with pytest.raises(
        RecordingError, match=r"metadata.json: missing: no Minari dataset 'cbet/kitchen/play-v0'"
    ) as err:
        read_minari(config)
    print(f"refused: {err.value}")
    folder = write_minari(ours.steps, ours.episodes, config)
    metadata = json.loads((folder / "data/metadata.json").read_text())
    (folder / "data/metadata.json").write_text(json.dumps({**metadata, "minari_version": "0.1.0"}))
    with pytest.raises(RecordingError, match=r"play-v0/data: Minari cannot open it .*0\.1\.0") as err:
        read_minari(config)
    print(f"refused: {err.value}")
    (folder / "data/metadata.json").write_text(json.dumps(metadata))
    with h5py.File(folder / "data/main_data.hdf5", "a") as file:  # a NaN in episode 1's observations
        file["episode_1/observations"][5, 40] = np.nan
    with pytest.raises(
        RecordingError, match=r"episode_000001: episode 1: state has 1 non-finite values \(first at step 5"
    ) as err:
        read_minari(config)
    print(f"refused: {err.value}")
    with h5py.File(folder / "data/main_data.hdf5", "a") as file:  # mend the NaN; edit Minari's own actions
        file["episode_1/observations"][5, 40] = 0.0
        file["episode_1/actions"][3, 2] += 0.5
    with pytest.raises(RecordingError, match=r"episode 1: actions and infos/.* disagree from step 3") as err:
        read_minari(config)
    print(f"refused: {err.value}")
    with h5py.File(folder / "data/main_data.hdf5", "a") as file:
        file["episode_1/actions"][3, 2] -= 0.5
    with pytest.raises(ValueError, match=r"MinariConfig.fps must be a positive number, got 0") as err:
        MinariConfig(dataset_id=config.dataset_id, datasets_path=config.datasets_path, fps=0)
    print(f"refused: {err.value}")
    with h5py.File(folder / "data/main_data.hdf5", "a") as file:
        del file["episode_1"]
    with pytest.raises(RecordingError, match=r"play-v0/data: Minari cannot read an episode") as err:
        read_minari(config)
    print(f"refused: {err.value}")
    # minari would follow the link: refused before it opens it
    _moved_out_and_linked("data/main_data.hdf5")(folder)
    with pytest.raises(
        RecordingError, match=r"main_data.hdf5: file resolves to .*outside the dataset"
    ) as err:
        read_minari(config)
    print(f"refused: {err.value}")


# ---------------------------------------------------------------- LeRobot v3 (pyarrow; lerobot does not install here)
def test_a_lerobot_v3_folder_as_lerobot_writes_it_imports_and_ours_exports_to_the_same_layout(recorded, tmp_path,
                                                                                            kitchen_recording):  # fmt: skip
    reference = tmp_path / "reference"
    write_lerobot_reference(reference, [e.state for e in recorded], [e.action for e in recorded], 12.5)
    imported = read_lerobot(reference)
    assert [len(e["state"]) for e in imported.episodes] == [len(e.state) for e in recorded]
    np.testing.assert_array_equal(imported.episodes[1]["action"], recorded[1].action)

    ours = _kitchen_tables(kitchen_recording)
    exported = write_lerobot(ours.steps, ours.episodes, tmp_path / "ours", list(KITCHEN.state_names),
                             list(KITCHEN.action_names))  # fmt: skip
    info, ref_info = (json.loads((f / "meta/info.json").read_text()) for f in (exported, reference))
    assert set(info) == set(ref_info) and info["codebase_version"] == "v3.0"
    assert {k: {f: v[f] for f in ("dtype", "shape")} for k, v in info["features"].items()} == \
        {k: {f: v[f] for f in ("dtype", "shape")} for k, v in ref_info["features"].items()}  # fmt: skip
    for part in ("data/chunk-000/file-000.parquet", "meta/tasks.parquet"):
        assert (
            pq.read_schema(exported / part).remove_metadata()
            == pq.read_schema(reference / part).remove_metadata()
        )
    ref_episodes = pq.read_schema(reference / "meta/episodes/chunk-000/file-000.parquet")
    our_episodes = pq.read_schema(exported / "meta/episodes/chunk-000/file-000.parquet")
    assert all(our_episodes.field(f.name).type == f.type for f in ref_episodes)
    stats = json.loads((exported / "meta/stats.json").read_text())
    assert set(stats["action"]) == {"min", "max", "mean", "std", "count", "q01", "q10", "q50", "q90", "q99"}
    # and back: the same states, actions, boundaries, seeds and splits
    back = ingest_imported(read_lerobot(exported).mapped(KITCHEN.import_episode), NO_SPLIT)
    for column in ("state", "action", "episode_index", "frame_index"):
        assert back.steps.column(column).equals(ours.steps.column(column)), column
    for column in ("episode_name", "first_row", "length", "seed", "split", "tasks_completed"):
        assert back.episodes.column(column).equals(ours.episodes.column(column)), column


def _rewrite_info(folder: Path, **changes) -> None:
    info = json.loads((folder / "meta/info.json").read_text())
    (folder / "meta/info.json").write_text(json.dumps({**info, **changes}))


def _resampled(folder: Path) -> None:
    path = folder / "data/chunk-000/file-000.parquet"
    table = pq.read_table(path)
    timestamp = table.column("timestamp").to_numpy().copy()
    timestamp[10] += 0.02
    pq.write_table(
        table.set_column(table.schema.get_field_index("timestamp"), "timestamp", pa.array(timestamp)), path
    )


def _nan_state(folder: Path) -> None:
    path = folder / "data/chunk-000/file-000.parquet"
    table = pq.read_table(path)
    state = column_to_numpy(table, "observation.state").copy()
    state[3, 5] = np.nan
    column = pa.FixedSizeListArray.from_arrays(pa.array(state.ravel()), state.shape[1])
    pq.write_table(table.set_column(0, "observation.state", column), path)


def _drop_episodes_column(folder: Path, column: str) -> None:
    path = folder / "meta/episodes/chunk-000/file-000.parquet"
    pq.write_table(pq.read_table(path).drop_columns([column]), path)


def _null_state_row(folder: Path) -> None:
    path = folder / "data/chunk-000/file-000.parquet"
    table = pq.read_table(path)
    state = table.column("observation.state").to_pylist()
    state[4] = None
    column = pa.array(state, table.schema.field("observation.state").type)
    pq.write_table(
        table.set_column(table.schema.get_field_index("observation.state"), "observation.state", column), path
    )


@pytest.mark.parametrize(
    "damage, where, problem",
    [
        (lambda f: _rewrite_info(f, codebase_version="v2.1"), "info.json", "convert_dataset_v21_to_v30"),
        (lambda f: _rewrite_info(f, codebase_version=None), "info.json", "has no codebase_version"),
        (lambda f: (f / "meta/info.json").unlink(), "info.json", "missing"),
        (lambda f: _rewrite_info(f, total_frames=7), "info.json", "the files hold 2 and"),
        (lambda f: (f / "data/chunk-000/file-000.parquet").unlink(), "data", "no data files"),
        (_resampled, "file-000.parquet", "frame 10 has timestamp"),
        (_nan_state, "file-000.parquet episode 0", "state has 1 non-finite values (first at step 3, dim 5"),
        (
            _moved_out_and_linked("data/chunk-000/file-000.parquet"),
            "data/chunk-000/file-000.parquet",
            "data file resolves to",
        ),
        (
            _moved_out_and_linked("meta/episodes/chunk-000/file-000.parquet"),
            "meta/episodes/chunk-000/file-000.parquet",
            "outside the dataset",
        ),
        (_moved_out_and_linked("meta/info.json"), "meta/info.json", "outside the dataset"),
        (
            lambda f: _rewrite_info(
                f, data_path="../elsewhere/data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
            ),
            "file-000.parquet",
            "is not a path inside the dataset",
        ),
        (lambda f: _rewrite_info(f, fps=0), "info.json", "fps must be a positive number, got 0"),
        (lambda f: _rewrite_info(f, fps="ten"), "info.json", "fps must be a positive number, got 'ten'"),
        (lambda f: _rewrite_info(f, fps=float("nan")), "info.json", "fps must be a positive number, got nan"),
        (lambda f: _rewrite_info(f, total_frames="7"), "info.json", "total_frames must be a count"),
        (
            lambda f: _drop_episodes_column(f, "length"),
            "meta/episodes/chunk-000/file-000.parquet",
            "has no column(s) ['length']",
        ),
        (_null_state_row, "file-000.parquet", "column 'observation.state' has 1 null rows (first at row 4)"),
    ],
    ids=[
        "v2",
        "no-version",
        "no-info",
        "frame-count",
        "no-data",
        "resampled",
        "nan",
        "data-symlink-out",
        "episodes-symlink-out",
        "info-symlink-out",
        "data-path-climbs-out",
        "fps-0",
        "fps-text",
        "fps-nan",
        "total-frames-text",
        "episodes-without-length",
        "null-state-row",
    ],
)
def test_bad_lerobot_folders_get_an_error_naming_the_file(recorded, tmp_path, damage, where, problem):
    folder = tmp_path / "lerobot"
    write_lerobot_reference(folder, [e.state for e in recorded], [e.action for e in recorded], 12.5)
    damage(folder)
    with pytest.raises(RecordingError) as err:
        read_lerobot(folder)
    print(f"refused: {err.value}")
    assert where in str(err.value) and problem in str(err.value)


def test_a_mapping_that_names_a_feature_the_dataset_lacks_is_refused(recorded, tmp_path):
    folder = tmp_path / "lerobot"
    write_lerobot_reference(folder, [e.state for e in recorded], [e.action for e in recorded], 12.5)
    with pytest.raises(
        RecordingError, match=r"info.json: the mapping names feature 'observation.joints'"
    ) as err:
        read_lerobot(folder, LeRobotConfig(state_key="observation.joints"))
    print(f"refused: {err.value}")


def test_each_format_is_a_read_only_catalog_source(recorded, tmp_path):
    write_bet_folder(tmp_path / "bet", recorded, time_first=False)
    write_lerobot_reference(
        tmp_path / "lerobot", [e.state for e in recorded], [e.action for e in recorded], 12.5
    )
    for source in (
        BetArraysDataset(path=str(tmp_path / "bet")),
        LeRobotSourceDataset(path=str(tmp_path / "lerobot")),
    ):
        assert source.exists() and len(source.load().read().episodes) == 2
        with pytest.raises(DatasetError, match="read-only"):
            source.save({})
    with pytest.raises(DatasetError, match="no Minari dataset here"):
        MinariSourceDataset(dataset_id="D4RL/kitchen/none-v0", datasets_path=str(tmp_path)).load()


def _our_metadata(folder: Path, edit) -> None:
    path = folder / "meta/episodes/chunk-000/file-000.parquet"
    table = pq.read_table(path)
    values = table.column("cbet_metadata").to_pylist()
    values[1] = edit(json.loads(values[1]))
    pq.write_table(table.set_column(table.schema.get_field_index("cbet_metadata"), "cbet_metadata",
                                    pa.array(values, pa.string())), path)  # fmt: skip


@pytest.mark.parametrize(
    "edit, problem",
    [
        (lambda m: "{not json", "episode 1: cbet_metadata is not JSON"),
        (lambda m: json.dumps([m]), "episode 1: cbet_metadata must be a JSON object, got list"),
        (lambda m: json.dumps({**m, "episode_name": ""}), "cbet_metadata.episode_name '' is not a file name"),
        (
            lambda m: json.dumps({**m, "episode_name": "../x"}),
            "cbet_metadata.episode_name '../x' is not a file name",
        ),
        (lambda m: json.dumps({**m, "env_id": 7}), "cbet_metadata.env_id has the wrong type (7)"),
        (lambda m: json.dumps({**m, "extra": "x"}), "cbet_metadata.extra has the wrong type ('x')"),
        (
            lambda m: json.dumps({**m, "seed": 2**64 - 1}),
            "seed must be an integer in [0, 9223372036854775807]",
        ),
    ],
    ids=[
        "not-json",
        "not-an-object",
        "empty-episode-name",
        "episode-name-climbs-out",
        "numeric-env-id",
        "extra-text",
        "seed-too-large",
    ],
)
def test_our_metadata_in_a_lerobot_export_is_checked(kitchen_recording, tmp_path, edit, problem):
    ours = _kitchen_tables(kitchen_recording)
    folder = write_lerobot(ours.steps, ours.episodes, tmp_path / "ours", list(KITCHEN.state_names),
                           list(KITCHEN.action_names))  # fmt: skip
    _our_metadata(folder, lambda m: edit(m))
    with pytest.raises(RecordingError) as err:
        read_lerobot(folder)
    print(f"refused: {err.value}")
    assert problem in str(err.value), str(err.value)
