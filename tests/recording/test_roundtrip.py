import json

import numpy as np
import pytest

from cbet_pipeline.data import IngestConfig, column_to_numpy, ingest_recordings, load_camera_frames
from cbet_pipeline.data.tables import read_table, write_table_atomic
from cbet_pipeline.recording import CameraSpec, EpisodeWriter, read_episode
from tests.conftest import write_synthetic_episode


def test_writer_reader_parquet_round_trip_is_exact(tmp_path):
    rng = np.random.default_rng(7)
    steps = 15
    state = rng.normal(size=(steps, 16)).astype(np.float32)
    action = (rng.normal(size=(steps, 2)) * 0.01).astype(np.float32)
    ts = np.arange(steps) * 0.1 + 1234.5
    frames = {c: rng.integers(0, 256, (steps, 24, 32, 3), dtype=np.uint8) for c in ("overhead", "front")}
    root = tmp_path / "raw"
    with EpisodeWriter(
        root / "episode_000000",
        "test/Env-v0",
        10,
        42,
        [CameraSpec("overhead", 32, 24), CameraSpec("front", 32, 24)],
    ) as w:
        for t in range(steps):
            w.add_step(ts[t], state[t], action[t], {c: frames[c][t] for c in frames})

    ep = read_episode(root / "episode_000000")
    np.testing.assert_array_equal(ep.state, state)
    np.testing.assert_array_equal(ep.action, action)
    np.testing.assert_array_equal(ep.timestamp, ts)
    for c in frames:
        np.testing.assert_array_equal(ep.frames[c], frames[c])  # lossless video
    assert ep.metadata["seed"] == 42 and ep.metadata["num_steps"] == steps

    result = ingest_recordings(root, IngestConfig(workers=1))
    write_table_atomic(result.steps, tmp_path / "steps.parquet")
    table = read_table(tmp_path / "steps.parquet")
    np.testing.assert_array_equal(column_to_numpy(table, "state"), state)
    np.testing.assert_array_equal(column_to_numpy(table, "action"), action)
    np.testing.assert_array_equal(table.column("timestamp").to_numpy(), ts)
    assert table.schema.field("state").type.list_size == 16
    assert str(table.schema.field("state").type.value_type) == "float"
    for c in frames:
        np.testing.assert_array_equal(load_camera_frames(table, root, c), frames[c])


def test_episode_is_published_only_when_closed(tmp_path):
    w = EpisodeWriter(tmp_path / "episode_000000", "test/Env-v0", 10, 0, [CameraSpec("front", 16, 16)])
    w.add_step(0.0, np.zeros(3), np.zeros(1), {"front": np.zeros((16, 16, 3), np.uint8)})
    assert not (tmp_path / "episode_000000").exists()  # only the hidden temporary folder
    w.close()
    assert (tmp_path / "episode_000000" / "metadata.json").is_file()
    assert [p.name for p in tmp_path.iterdir()] == ["episode_000000"]


def test_a_crash_while_recording_leaves_nothing(tmp_path):
    with pytest.raises(RuntimeError):
        with EpisodeWriter(tmp_path / "episode_000000", "t", 10, 0, [CameraSpec("front", 16, 16)]) as w:
            w.add_step(0.0, np.zeros(3), np.zeros(1), {"front": np.zeros((16, 16, 3), np.uint8)})
            raise RuntimeError("robot e-stop")
    assert list(tmp_path.iterdir()) == []


def test_writer_refuses_wrong_frames_and_overwrites(tmp_path):
    write_synthetic_episode(tmp_path)
    with pytest.raises(FileExistsError):
        EpisodeWriter(tmp_path / "episode_000000", "t", 10, 0, [])
    with pytest.raises(ValueError, match="lacks frames"):
        with EpisodeWriter(tmp_path / "e1", "t", 10, 0, [CameraSpec("front", 16, 16)]) as w:
            w.add_step(0.0, np.zeros(3), np.zeros(1), {})
    with pytest.raises(ValueError, match="uint8"):
        with EpisodeWriter(tmp_path / "e2", "t", 10, 0, [CameraSpec("front", 16, 16)]) as w:
            w.add_step(0.0, np.zeros(3), np.zeros(1), {"front": np.zeros((8, 16, 3), np.uint8)})


def test_simulator_recording_reads_back(tmp_path):
    from cbet_pipeline.envs.blockpush.collect import CollectConfig, record_episode
    from cbet_pipeline.envs.blockpush.env import BlockPushMultimodalEnv

    env = BlockPushMultimodalEnv(camera_size=32)
    outcome = record_episode(env, tmp_path / "episode_000000", seed=5, config=CollectConfig(camera_size=32))
    env.close()
    ep = read_episode(tmp_path / "episode_000000")
    meta = json.loads((tmp_path / "episode_000000" / "metadata.json").read_text())
    assert ep.num_steps == outcome["num_steps"] == meta["num_steps"]
    assert ep.frames["overhead"].shape == (ep.num_steps, 32, 32, 3)
    assert meta["env_id"] == "cbet_pipeline/BlockPushMultimodal-v0"
    assert meta["extra"]["mode"] in range(4) and "outcome" in meta["extra"]
    np.testing.assert_array_equal(ep.action[-1], [0, 0])  # the final state is held
    np.testing.assert_allclose(np.diff(ep.timestamp), 0.1)
