"""LeRobot v3 cameras: our export's videos (several episodes per MP4) against lerobot's own
layout, the round trip of real block-push frames, and videos that do not match their index."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from cbet_pipeline.data import IngestConfig, column_to_numpy, ingest_recordings, load_camera_frames
from cbet_pipeline.data.foreign.lerobot import LeRobotConfig, LeRobotVideoConfig, read_lerobot, write_lerobot
from cbet_pipeline.data.ingest import ingest_imported
from cbet_pipeline.envs.blockpush.collect import CollectConfig, collect_play_dataset
from cbet_pipeline.recording import RecordingError, VideoWriter
from tests.lerobot_reference import write_lerobot_reference

CAMERAS = ("overhead", "front")
MAPPING = LeRobotConfig(camera_keys={c: f"observation.images.{c}" for c in CAMERAS})
LOSSLESS = LeRobotVideoConfig(codec="libx264rgb", crf=0, preset="ultrafast")
NO_SPLIT = IngestConfig(validation_fraction=0.0, workers=1)
LOSSY_PSNR_DB = (
    30.0  # the stated bound for lerobot's AV1 default (34.1 dB measured at 96 px, docs/formats.md)
)


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """Three real block-push episodes with both cameras (32 px), and their tables."""
    raw = tmp_path_factory.mktemp("blockpush") / "raw"
    collect_play_dataset(raw, CollectConfig(num_episodes=3, workers=1, camera_size=32, max_steps=60))
    return raw, ingest_recordings(raw, NO_SPLIT)


def _psnr(a: np.ndarray, b: np.ndarray) -> float:
    mse = float(((a.astype(np.float64) - b) ** 2).mean())
    return float("inf") if mse == 0 else 10 * np.log10(255**2 / mse)


@pytest.mark.parametrize("video, files_size_mb", [(LOSSLESS, 200), (LOSSLESS, 0), (LeRobotVideoConfig(), 200)],
                         ids=["lossless-one-file", "lossless-file-per-episode", "lerobot-av1"])  # fmt: skip
def test_ours_to_lerobot_and_back_keeps_every_frame(recorded, tmp_path, video, files_size_mb):
    raw, ours = recorded
    video = LeRobotVideoConfig(**{**video.__dict__, "video_files_size_in_mb": files_size_mb})
    folder = write_lerobot(ours.steps, ours.episodes, tmp_path / "lerobot", raw_root=raw, video=video)
    files = sorted((folder / "videos/observation.images.overhead/chunk-000").glob("*.mp4"))
    assert len(files) == (1 if files_size_mb else 3)
    back = ingest_imported(read_lerobot(folder, MAPPING), NO_SPLIT)
    for column in ("state", "action", "episode_index", "frame_index"):
        assert back.steps.column(column).equals(ours.steps.column(column)), column
    for column in ("episode_name", "first_row", "length", "seed"):
        assert back.episodes.column(column).equals(ours.episodes.column(column)), column
    lengths = ours.episodes.column("length").to_numpy()
    if files_size_mb:  # one shared file: each episode's frames start where the previous ones end
        first = back.steps.column("overhead_frame").to_numpy()[ours.episodes.column("first_row").to_numpy()]
        np.testing.assert_array_equal(first, np.concatenate([[0], np.cumsum(lengths)[:-1]]))
    for camera in CAMERAS:
        theirs, mine = (
            load_camera_frames(back.steps, folder, camera),
            load_camera_frames(ours.steps, raw, camera),
        )
        if video.codec == "libx264rgb":
            np.testing.assert_array_equal(theirs, mine)
        else:
            assert _psnr(theirs, mine) > LOSSY_PSNR_DB, camera


def test_our_video_layout_is_lerobots(recorded, tmp_path):
    raw, ours = recorded
    states = [
        column_to_numpy(ours.steps, "state")[f : f + n]
        for f, n in zip(
            ours.episodes.column("first_row").to_numpy(), ours.episodes.column("length").to_numpy()
        )
    ]
    actions = [
        column_to_numpy(ours.steps, "action")[f : f + n]
        for f, n in zip(
            ours.episodes.column("first_row").to_numpy(), ours.episodes.column("length").to_numpy()
        )
    ]
    frames = {c: [load_camera_frames(ours.steps.slice(f, n), raw, c) for f, n in
                  zip(ours.episodes.column("first_row").to_numpy(), ours.episodes.column("length").to_numpy())]
              for c in CAMERAS}  # fmt: skip
    reference = tmp_path / "reference"
    write_lerobot_reference(reference, states, actions, 10.0, frames)
    exported = write_lerobot(ours.steps, ours.episodes, tmp_path / "ours", raw_root=raw)
    info, ref_info = (json.loads((f / "meta/info.json").read_text()) for f in (exported, reference))
    for key in ("observation.images.overhead", "observation.images.front"):
        assert {k: v for k, v in info["features"][key].items() if k != "info"} == \
            {k: v for k, v in ref_info["features"][key].items() if k != "info"}  # fmt: skip
        assert set(info["features"][key]["info"]) == set(ref_info["features"][key]["info"])
        assert info["features"][key]["info"]["video.codec"] == "av1"
    assert info["video_path"] == ref_info["video_path"]
    ref_episodes = pq.read_schema(reference / "meta/episodes/chunk-000/file-000.parquet")
    our_episodes = pq.read_schema(exported / "meta/episodes/chunk-000/file-000.parquet")
    assert all(our_episodes.field(f.name).type == f.type for f in ref_episodes)
    assert (
        "observation.images.front" not in pq.read_schema(exported / "data/chunk-000/file-000.parquet").names
    )
    stats = json.loads((exported / "meta/stats.json").read_text())["observation.images.overhead"]
    assert np.array(stats["mean"]).shape == (3, 1, 1) and 0 < np.array(stats["std"]).min() < 0.5
    # lerobot's own folder (episodes encoded apart, remuxed into one file) reads back too
    imported = ingest_imported(read_lerobot(reference, MAPPING), NO_SPLIT)
    assert _psnr(load_camera_frames(imported.steps, reference, "front"), load_camera_frames(ours.steps, raw, "front")) \
        > LOSSY_PSNR_DB  # fmt: skip


def _episodes_column(folder: Path, column: str, change) -> None:
    path = folder / "meta/episodes/chunk-000/file-000.parquet"
    table = pq.read_table(path)
    values = table.column(column).to_pylist()
    table = table.set_column(table.schema.get_field_index(column), column, pa.array(change(values)))
    pq.write_table(table, path)


def _slow_video(folder: Path) -> None:
    """The overhead file re-encoded at twice the dataset's rate (same frame count)."""
    path = folder / "videos/observation.images.overhead/chunk-000/file-000.mp4"
    frames = load_camera_frames(_steps_of(folder), folder, "overhead")
    with VideoWriter(path, frames.shape[2], frames.shape[1], 20.0) as writer:
        for frame in frames:
            writer.write(frame)


def _steps_of(folder: Path) -> pa.Table:
    return ingest_imported(read_lerobot(folder, MAPPING), NO_SPLIT).steps


def _short_video(folder: Path) -> None:
    path = folder / "videos/observation.images.front/chunk-000/file-000.mp4"
    frames = load_camera_frames(_steps_of(folder), folder, "front")[:-5]
    with VideoWriter(path, frames.shape[2], frames.shape[1], 10.0) as writer:
        for frame in frames:
            writer.write(frame)


def _video_path(folder: Path, video_path: str) -> None:
    info = json.loads((folder / "meta/info.json").read_text())
    (folder / "meta/info.json").write_text(json.dumps({**info, "video_path": video_path}))


def _video_linked_out(folder: Path) -> None:
    path = folder / "videos/observation.images.front/chunk-000/file-000.mp4"
    outside = folder.parent / "outside.mp4"
    path.rename(outside)
    path.symlink_to(outside)


@pytest.mark.parametrize(
    "damage, where, problem",
    [
        (
            lambda f: _video_path(f, "../../{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"),
            "file-000.mp4",
            "is not a path inside the dataset",
        ),
        (
            lambda f: _video_path(f, str(f.parent / "{video_key}-{chunk_index:03d}-{file_index:03d}.mp4")),
            "-000-000.mp4",
            "is not a path inside the dataset",
        ),
        (_video_linked_out, "front/chunk-000/file-000.mp4", "outside the dataset"),
        (_short_video, "front/chunk-000/file-000.mp4", "frames but the streams have"),
        (_slow_video, "overhead/chunk-000/file-000.mp4", "the video's rate differs from the dataset's"),
        (
            lambda f: (f / "videos/observation.images.front/chunk-000/file-000.mp4").unlink(),
            "file-000.mp4",
            "video file is missing",
        ),
        (
            lambda f: _episodes_column(
                f, "videos/observation.images.overhead/from_timestamp", lambda v: [v[0], v[1] + 0.03, *v[2:]]
            ),
            "overhead/chunk-000/file-000.mp4",
            "episode 1: from_timestamp",
        ),
        (
            lambda f: _episodes_column(
                f, "videos/observation.images.front/to_timestamp", lambda v: [v[0] + 0.5, *v[1:]]
            ),
            "front/chunk-000/file-000.mp4",
            "episode 0: observation.images.front spans",
        ),
    ],
    ids=[
        "video-path-climbs-out",
        "absolute-video-path",
        "video-symlink-out",
        "too-few-frames",
        "other-fps",
        "missing-video",
        "between-frames",
        "wrong-span",
    ],
)
def test_videos_that_disagree_with_the_episode_index_are_refused(recorded, tmp_path, damage, where, problem):
    raw, ours = recorded
    folder = write_lerobot(ours.steps, ours.episodes, tmp_path / "lerobot", raw_root=raw, video=LOSSLESS)
    damage(folder)
    with pytest.raises(RecordingError) as err:
        read_lerobot(folder, MAPPING)
    print(f"refused: {err.value}")
    assert where in str(err.value) and problem in str(err.value), str(err.value)


def test_a_camera_mapped_to_a_feature_that_is_not_a_video_is_refused(recorded, tmp_path):
    raw, ours = recorded
    folder = write_lerobot(ours.steps, ours.episodes, tmp_path / "lerobot", raw_root=raw, video=LOSSLESS)
    with pytest.raises(
        RecordingError, match=r"info.json: feature 'action' \(camera 'overhead'\) is 'float32'"
    ) as err:
        read_lerobot(folder, LeRobotConfig(camera_keys={"overhead": "action"}))
    print(f"refused: {err.value}")
    with pytest.raises(RecordingError, match="the mapping names feature 'observation.images.wrist'") as err:
        read_lerobot(folder, LeRobotConfig(camera_keys={"wrist": "observation.images.wrist"}))
    print(f"refused: {err.value}")


def test_a_failed_export_leaves_the_previous_one_whole(recorded, tmp_path):
    raw, ours = recorded
    folder = write_lerobot(ours.steps, ours.episodes, tmp_path / "lerobot", raw_root=raw, video=LOSSLESS)
    before = sorted(p.relative_to(folder) for p in folder.rglob("*"))
    broken = tmp_path / "raw_without_front"
    shutil.copytree(raw, broken)
    next(broken.rglob("front.mp4")).unlink()
    with pytest.raises(FileNotFoundError, match="front.mp4: video of camera 'front' is missing"):
        write_lerobot(ours.steps, ours.episodes, folder, raw_root=broken, video=LOSSLESS)
    assert sorted(p.relative_to(folder) for p in folder.rglob("*")) == before
    assert [p.name for p in tmp_path.iterdir() if p.name.startswith(".")] == []
