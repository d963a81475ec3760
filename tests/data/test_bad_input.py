"""Every kind of bad raw input stops ingest with the episode and the problem named."""

import json
import shutil

import numpy as np
import pytest

from cbet_pipeline.data import IngestConfig, ingest_recordings
from cbet_pipeline.recording import RecordingError, read_episode


def _streams(ep):
    with np.load(ep / "streams.npz") as z:
        return {k: z[k] for k in z.files}


def truncate_video(ep):
    path = ep / "front.mp4"
    path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])


def corrupt_video(ep):
    (ep / "overhead.mp4").write_bytes(b"\x00garbage" * 200)


def unequal_streams(ep):
    s = _streams(ep)
    s["action"] = s["action"][:-2]
    np.savez(ep / "streams.npz", **s)


def nan_in_state(ep):
    s = _streams(ep)
    s["state"][3, 5] = np.nan
    np.savez(ep / "streams.npz", **s)


def inf_in_action(ep):
    s = _streams(ep)
    s["action"][1, 0] = np.inf
    np.savez(ep / "streams.npz", **s)


def missing_metadata(ep):
    (ep / "metadata.json").unlink()


def wrong_schema_version(ep):
    meta = json.loads((ep / "metadata.json").read_text())
    meta["schema_version"] = "0.3"
    (ep / "metadata.json").write_text(json.dumps(meta))


def missing_metadata_field(ep):
    meta = json.loads((ep / "metadata.json").read_text())
    del meta["fps"]
    (ep / "metadata.json").write_text(json.dumps(meta))


def broken_json(ep):
    (ep / "metadata.json").write_text("{not json")


def empty_folder(ep):
    shutil.rmtree(ep)
    ep.mkdir()


def missing_video(ep):
    (ep / "front.mp4").unlink()


def wrong_state_shape(ep):
    s = _streams(ep)
    s["state"] = s["state"].reshape(-1)
    np.savez(ep / "streams.npz", **s)


BAD_INPUTS = {
    truncate_video: "front",
    corrupt_video: "overhead",
    unequal_streams: "different lengths",
    nan_in_state: "NaN",
    inf_in_action: "inf",
    missing_metadata: "missing metadata.json",
    wrong_schema_version: "unsupported schema_version '0.3'",
    missing_metadata_field: "fps",
    broken_json: "not valid JSON",
    empty_folder: "empty episode folder",
    missing_video: "missing",
    wrong_state_shape: "state must be 2-D",
}


@pytest.mark.parametrize("damage", list(BAD_INPUTS), ids=lambda f: f.__name__)
def test_bad_episode_is_named_with_its_problem(synthetic_dataset, damage):
    bad = synthetic_dataset / "episode_000002"
    damage(bad)
    with pytest.raises(RecordingError) as err:
        ingest_recordings(synthetic_dataset, IngestConfig(workers=1))
    message = str(err.value)
    assert "episode_000002" in message
    assert BAD_INPUTS[damage] in message, message
    with pytest.raises(RecordingError, match="episode_000002"):
        read_episode(bad)


def test_parallel_ingest_reports_the_same_error(synthetic_dataset):
    nan_in_state(synthetic_dataset / "episode_000001")
    with pytest.raises(RecordingError, match="episode_000001.*NaN"):
        ingest_recordings(synthetic_dataset, IngestConfig(workers=2))


def test_skip_bad_episodes_leaves_them_out_and_reports_them(synthetic_dataset):
    truncate_video(synthetic_dataset / "episode_000001")
    missing_metadata(synthetic_dataset / "episode_000003")
    result = ingest_recordings(synthetic_dataset, IngestConfig(workers=2, skip_bad_episodes=True))
    assert result.episodes.column("episode_name").to_pylist() == ["episode_000000", "episode_000002"]
    assert [b["episode"] for b in result.bad_episodes] == ["episode_000001", "episode_000003"]
    assert result.metrics()["bad_episodes"] == 2


def test_missing_camera_is_a_clear_error(tmp_path):
    from tests.conftest import write_synthetic_episode

    write_synthetic_episode(tmp_path / "raw", cameras=("overhead",))
    with pytest.raises(RecordingError, match="camera 'front' is missing"):
        ingest_recordings(tmp_path / "raw", IngestConfig(workers=1, required_cameras=("overhead", "front")))


def test_empty_dataset_is_a_clear_error(tmp_path):
    (tmp_path / "raw").mkdir()
    with pytest.raises(RecordingError, match="no episode folders"):
        ingest_recordings(tmp_path / "raw", IngestConfig(workers=1))
