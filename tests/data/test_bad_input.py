"""The bad-input matrix: every kind of damaged raw recording, and what ingest must do with it.

Each case copies one tiny shared recording (4 episodes, written once per session), damages it
and says what must happen:

    refused   ingest raises RecordingError naming the episode and the problem; with
              skip_bad_episodes=True exactly that episode is skipped and the others ingest
              correctly; tables written before are left byte for byte as they were
    accepted  ingest succeeds and the tables hold exactly what the files on disk hold

Undetectable by design: a camera file swapped for another video of the same size and frame
count (case `another_video_with_the_same_frame_count`) is accepted; only a checksum recorded
at collection time could tell.

`pytest -s tests/data/test_bad_input.py` prints the counts (test_matrix_summary).
"""

from __future__ import annotations

import io
import json
import os
import shutil
import zipfile
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pytest

from cbet_pipeline.data import IngestConfig, column_to_numpy, ingest_recordings, load_camera_frames
from cbet_pipeline.data.tables import PlayTables, read_play_tables, write_play_tables
from cbet_pipeline.recording import RecordingError, VideoWriter, read_episode, read_video
from tests.conftest import files_under

REFUSED, ACCEPTED = "refused", "accepted"
TARGET = 2  # the episode a case damages unless it says otherwise (10 steps, seed 2)
OUTCOMES: dict[str, dict[str, bool]] = {}  # case name -> what happened, for test_matrix_summary


@dataclass
class Site:
    """Where a case runs: a copy of the dataset, a folder outside it, and the folder holding it."""

    root: Path  # the dataset: <project>/data/raw
    outside: Path
    project: Path

    def ep(self, index: int = TARGET) -> Path:
        return self.root / f"episode_{index:06d}"


@dataclass(frozen=True)
class Case:
    name: str
    damage: Callable[[Site], None]
    expect: str
    problem: str = ""  # a substring of the RecordingError message (refused cases)
    episode: int = TARGET  # the episode that must be blamed
    cross_episode: bool = False  # only visible next to the other episodes (read_episode alone accepts it)
    config: dict = field(default_factory=dict)  # IngestConfig overrides


# --------------------------------------------------------------------------- damage helpers


def _streams(ep: Path) -> dict[str, np.ndarray]:
    with np.load(ep / "streams.npz") as z:
        return {k: z[k] for k in z.files}


def _edit_streams(edit: Callable[[dict[str, np.ndarray]], None]) -> Callable[[Site], None]:
    def damage(site: Site) -> None:
        s = _streams(site.ep())
        edit(s)
        np.savez(site.ep() / "streams.npz", **s)

    return damage


def _meta(ep: Path) -> dict:
    return json.loads((ep / "metadata.json").read_text())


def _edit_meta(edit: Callable[[dict], None], episode: int = TARGET) -> Callable[[Site], None]:
    def damage(site: Site) -> None:
        meta = _meta(site.ep(episode))
        edit(meta)
        (site.ep(episode) / "metadata.json").write_text(json.dumps(meta))

    return damage


def _set_meta(path: str, value) -> Callable[[Site], None]:
    """Set a metadata field by a dotted path, e.g. 'extra.mode' or 'cameras.0.width'."""
    *parents, last = path.split(".")

    def edit(meta: dict) -> None:
        node = meta
        for key in parents:
            node = node[int(key)] if isinstance(node, list) else node[key]
        node[int(last) if isinstance(node, list) else last] = value

    return _edit_meta(edit)


def _del_meta(key: str) -> Callable[[Site], None]:
    return _edit_meta(lambda meta: meta.pop(key))


def _npy(array: np.ndarray) -> bytes:
    buffer = io.BytesIO()
    np.lib.format.write_array(buffer, array, allow_pickle=True)
    return buffer.getvalue()


def _write_npz(ep: Path, members: dict[str, bytes], deflated: tuple[str, ...] = ()) -> None:
    with zipfile.ZipFile(ep / "streams.npz", "w") as archive:
        for name, data in members.items():
            method = zipfile.ZIP_DEFLATED if name in deflated else zipfile.ZIP_STORED
            archive.writestr(zipfile.ZipInfo(name), data, compress_type=method)


def _npz_with(
    edit: Callable[[dict[str, bytes]], None], deflated: tuple[str, ...] = ()
) -> Callable[[Site], None]:
    def damage(site: Site) -> None:
        members = {f"{k}.npy": _npy(v) for k, v in _streams(site.ep()).items()}
        edit(members)
        _write_npz(site.ep(), members, deflated)

    return damage


def _terabyte_header(members: dict[str, bytes]) -> None:
    header = io.BytesIO()
    np.lib.format.write_array_header_1_0(
        header, {"descr": "<f4", "fortran_order": False, "shape": (10**12, 16)}
    )
    members["state.npy"] = header.getvalue() + b"\0" * 64  # claims 64 TB, holds 64 bytes


def _cut(camera: str, fraction: float) -> Callable[[Site], None]:
    def damage(site: Site) -> None:
        path = site.ep() / f"{camera}.mp4"
        path.write_bytes(path.read_bytes()[: int(path.stat().st_size * fraction)])

    return damage


def _write_bytes(relative: str, data: bytes) -> Callable[[Site], None]:
    return lambda site: (site.ep() / relative).write_bytes(data)


def _unlink(relative: str) -> Callable[[Site], None]:
    return lambda site: (site.ep() / relative).unlink()


def _make_folder(relative: str) -> Callable[[Site], None]:
    def damage(site: Site) -> None:
        (site.ep() / relative).unlink()
        (site.ep() / relative).mkdir()

    return damage


def _copy_from(source: str, relative: str) -> Callable[[Site], None]:
    """Put another file of the dataset ('episode_000001/front.mp4') in place of `relative`."""
    return lambda site: shutil.copyfile(site.root / source, site.ep() / relative)


def _wrong_resolution(site: Site) -> None:
    with VideoWriter(site.ep() / "front.mp4", 16, 16, fps=10) as video:
        for _ in range(10):
            video.write(np.zeros((16, 16, 3), np.uint8))


def _move_and_link(relative: str, where: Callable[[Site], Path]) -> Callable[[Site], None]:
    """Move a file of the target episode to `where(site)` and leave a symlink in its place."""

    def damage(site: Site) -> None:
        target = where(site)
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.move(site.ep() / relative, target)
        (site.ep() / relative).symlink_to(target)

    return damage


def _link_to(relative: str, target: str) -> Callable[[Site], None]:
    def damage(site: Site) -> None:
        (site.ep() / relative).unlink()
        (site.ep() / relative).symlink_to(target)

    return damage


def _dvc_repo(site: Site) -> Path:
    (site.project / ".dvc").mkdir(exist_ok=True)
    return site.project / ".dvc" / "cache" / "files" / "md5" / "3f" / "0a9c2e41d5b8e7f6a1b2c3d4e5f60718"


def _configured_dvc_cache(site: Site) -> Path:
    (site.project / ".dvc").mkdir(exist_ok=True)
    (site.project / ".dvc" / "config").write_text(
        "[core]\n    analytics = false\n[cache]\n    dir = ../../dvc-cache\n"
    )
    return site.project.parent / "dvc-cache" / "files" / "md5" / "3f" / "0a9c2e41d5b8e7f6a1b2c3d4e5f60718"


def _move_episode_outside(site: Site) -> None:
    shutil.move(site.ep(), site.outside / site.ep().name)
    site.ep().symlink_to(site.outside / site.ep().name)


def _empty_folder(site: Site) -> None:
    shutil.rmtree(site.ep())
    site.ep().mkdir()


def _add_camera(episode: int) -> Callable[[Site], None]:
    def damage(site: Site) -> None:
        ep = site.ep(episode)
        shutil.copyfile(ep / "overhead.mp4", ep / "side.mp4")
        meta = _meta(ep)
        meta["cameras"].append({**meta["cameras"][0], "name": "side", "file": "side.mp4"})
        (ep / "metadata.json").write_text(json.dumps(meta))

    return damage


def _drop_camera(site: Site) -> None:
    meta = _meta(site.ep())
    meta["cameras"] = [c for c in meta["cameras"] if c["name"] != "front"]
    (site.ep() / "metadata.json").write_text(json.dumps(meta))
    (site.ep() / "front.mp4").unlink()


def _rename_camera_file(new: str, stale_from: str | None = None) -> Callable[[Site], None]:
    """Rename front.mp4 and name the new file in metadata; optionally leave a stale front.mp4."""

    def damage(site: Site) -> None:
        (site.ep() / "front.mp4").rename(site.ep() / new)
        if stale_from:
            shutil.copyfile(site.root / stale_from, site.ep() / "front.mp4")
        _set_meta("cameras.1.file", new)(site)

    return damage


def _resize(stream: str, size: int, episode: int = TARGET) -> Callable[[Site], None]:
    def damage(site: Site) -> None:
        s = _streams(site.ep(episode))
        s[stream] = np.resize(s[stream], (len(s[stream]), size)).astype(np.float32)
        np.savez(site.ep(episode) / "streams.npz", **s)

    return damage


def _stray_files(site: Site) -> None:
    (site.root / "README.txt").write_text("collected on the lab robot")
    (site.root / ".DS_Store").write_bytes(b"\0\1")
    (site.root / ".thumbnails").mkdir()
    (site.ep() / "notes.txt").write_text("operator: alice")
    (site.ep() / ".DS_Store").write_bytes(b"\0\1")
    (site.ep() / "debug").mkdir()
    (site.ep() / "debug" / "log.txt").write_text("ok")


def _stray_root_folder(site: Site) -> None:
    (site.root / "plots").mkdir()
    (site.root / "plots" / "play.png").write_bytes(b"\x89PNG")


def _rename_episode(new: str) -> Callable[[Site], None]:
    return lambda site: site.ep().rename(site.root / new)


def _zero_steps(site: Site) -> None:
    s = _streams(site.ep())
    np.savez(site.ep() / "streams.npz", **{k: v[:0] for k, v in s.items()})
    _set_meta("num_steps", 0)(site)


def _set(stream: str, index, value) -> Callable[[dict], None]:
    def edit(s: dict) -> None:
        s[stream][index] = value

    return edit


def _as(stream: str, dtype) -> Callable[[dict], None]:
    def edit(s: dict) -> None:
        s[stream] = s[stream].astype(dtype)

    return edit


def _overflow(stream: str) -> Callable[[dict], None]:
    def edit(s: dict) -> None:
        s[stream] = s[stream].astype(np.float64)
        s[stream][4, 1] = 1e300  # finite as float64, inf as float32

    return edit


# --------------------------------------------------------------------------- the matrix

CASES = [
    # videos
    Case("truncated_video_50_percent", _cut("front", 0.5), REFUSED, "front.mp4: cannot decode video"),
    Case("truncated_video_90_percent", _cut("front", 0.9), REFUSED, "front.mp4: cannot decode video"),
    Case(
        "video_of_random_bytes",
        _write_bytes("overhead.mp4", np.random.default_rng(0).bytes(5000)),
        REFUSED,
        "cannot decode video",
    ),
    Case("empty_video_file", _write_bytes("overhead.mp4", b""), REFUSED, "cannot decode video"),
    Case(
        "video_of_the_wrong_resolution",
        _wrong_resolution,
        REFUSED,
        "frames are 16x16 (frame 0), metadata says 32x24",
    ),
    Case(
        "another_episodes_video_with_fewer_frames",
        _copy_from("episode_000001/front.mp4", "front.mp4"),
        REFUSED,
        "video has 9 frames but the streams have 10 steps",
    ),
    Case(
        "another_episodes_video_with_more_frames",
        _copy_from("episode_000003/front.mp4", "front.mp4"),
        REFUSED,
        "more frames than the 10 steps",
    ),
    Case(
        "another_video_with_the_same_frame_count",
        _copy_from("episode_000002/overhead.mp4", "front.mp4"),
        ACCEPTED,
    ),  # undetectable without a recorded checksum
    Case("missing_video", _unlink("front.mp4"), REFUSED, "video file is missing"),
    Case("video_is_a_folder", _make_folder("front.mp4"), REFUSED, "not a regular file"),
    Case(
        "video_symlinked_outside_the_dataset",
        _move_and_link("front.mp4", lambda s: s.outside / "front.mp4"),
        REFUSED,
        "outside the dataset",
    ),
    Case("video_symlinked_to_dev_zero", _link_to("front.mp4", "/dev/zero"), REFUSED, "outside the dataset"),
    Case(
        "video_symlinked_to_dev_zero_in_an_allowed_root",
        _link_to("front.mp4", "/dev/zero"),
        REFUSED,
        "not a regular file",
        config={"allowed_roots": ("/dev",)},
    ),
    Case(
        "video_symlinked_inside_the_dataset",
        _move_and_link("front.mp4", lambda s: s.root / ".shared" / "f.mp4"),
        ACCEPTED,
    ),
    Case("video_symlinked_into_the_dvc_cache", _move_and_link("front.mp4", _dvc_repo), ACCEPTED),
    Case(
        "video_symlinked_into_a_configured_dvc_cache",
        _move_and_link("front.mp4", _configured_dvc_cache),
        ACCEPTED,
    ),
    Case(
        "video_symlinked_into_an_allowed_root",
        _move_and_link("front.mp4", lambda s: s.outside / "front.mp4"),
        ACCEPTED,
        config={"allowed_roots": ("<outside>",)},
    ),
    # streams.npz
    Case(
        "streams_of_unequal_length",
        _edit_streams(lambda s: s.update(action=s["action"][:-2])),
        REFUSED,
        "different lengths",
    ),
    Case(
        "nan_in_state",
        _edit_streams(_set("state", (3, 5), np.nan)),
        REFUSED,
        "state holds 1 non-finite values (NaN)",
    ),
    Case(
        "inf_in_action",
        _edit_streams(_set("action", (1, 0), np.inf)),
        REFUSED,
        "action holds 1 non-finite values (inf)",
    ),
    Case(
        "nan_in_timestamp",
        _edit_streams(_set("timestamp", 4, np.nan)),
        REFUSED,
        "timestamp holds 1 non-finite",
    ),
    Case(
        "inf_in_timestamp",
        _edit_streams(_set("timestamp", 9, np.inf)),
        REFUSED,
        "timestamp holds 1 non-finite values (inf)",
    ),
    Case("int32_state", _edit_streams(_as("state", np.int32)), REFUSED, "state must be floating point"),
    Case(
        "equal_timestamps",
        _edit_streams(_set("timestamp", 5, 0.4)),
        REFUSED,
        "not strictly increasing (step 5: 0.4 after 0.4)",
    ),
    Case(
        "decreasing_timestamps",
        _edit_streams(_set("timestamp", 7, 0.1)),
        REFUSED,
        "not strictly increasing (step 7",
    ),
    Case("zero_steps", _zero_steps, REFUSED, "field 'num_steps' must be an int from 1"),
    Case(
        "state_of_one_dimension",
        _edit_streams(lambda s: s.update(state=s["state"].reshape(-1))),
        REFUSED,
        "state must be 2-D",
    ),
    Case("missing_stream", _npz_with(lambda m: m.pop("action.npy")), REFUSED, "lacks streams ['action']"),
    Case(
        "streams_of_random_bytes",
        _write_bytes("streams.npz", b"PK\3\4" + bytes(300)),
        REFUSED,
        "cannot be read",
    ),
    Case("streams_is_a_folder", _make_folder("streams.npz"), REFUSED, "streams.npz is a folder"),
    Case(
        "streams_symlinked_to_dev_zero", _link_to("streams.npz", "/dev/zero"), REFUSED, "outside the dataset"
    ),
    Case(
        "streams_symlinked_to_dev_zero_in_an_allowed_root",
        _link_to("streams.npz", "/dev/zero"),
        REFUSED,
        "not a regular file",
        config={"allowed_roots": ("/dev",)},
    ),
    Case("npy_header_claiming_terabytes", _npz_with(_terabyte_header), REFUSED, "more than the cap"),
    Case(
        "npy_member_larger_than_its_header",
        _npz_with(lambda m: m.update({"state.npy": m["state.npy"] + bytes(99)})),
        REFUSED,
        "data bytes but its header declares",
    ),
    Case(
        "object_array",
        _npz_with(lambda m: m.update({"state.npy": _npy(np.array([{"x": 1}] * 10))})),
        REFUSED,
        "holds Python objects",
    ),
    Case(
        "extra_pickled_member",
        _npz_with(lambda m: m.update({"notes.npy": _npy(np.array([None, "x"]))})),
        REFUSED,
        "unknown members ['notes.npy']",
    ),
    Case(
        "extra_compressed_member",
        _npz_with(lambda m: m.update({"z.npy": _npy(np.zeros(10**5))}), deflated=("z.npy",)),
        REFUSED,
        "unknown members ['z.npy']",
    ),
    Case("compressed_streams", _npz_with(lambda m: None, deflated=("state.npy",)), REFUSED, "is compressed"),
    Case(
        "float64_state_overflowing_float32",
        _edit_streams(_overflow("state")),
        REFUSED,
        "state holds 1 non-finite values (values too large for float32), first at step 4",
    ),
    Case(
        "float64_action_overflowing_float32",
        _edit_streams(_overflow("action")),
        REFUSED,
        "action holds 1 non-finite values (values too large for float32)",
    ),
    Case("float64_state_in_range", _edit_streams(_as("state", np.float64)), ACCEPTED),
    # metadata.json
    Case("metadata_invalid_json", _write_bytes("metadata.json", b"{not json"), REFUSED, "not valid JSON"),
    Case(
        "metadata_not_utf8",
        _write_bytes("metadata.json", '{"env_id": "caf\xe9"}'.encode("latin-1")),
        REFUSED,
        "not UTF-8",
    ),
    Case(
        "metadata_a_json_array", _write_bytes("metadata.json", b"[1, 2]"), REFUSED, "must hold a JSON object"
    ),
    Case("metadata_missing", _unlink("metadata.json"), REFUSED, "missing metadata.json"),
    Case("metadata_is_a_folder", _make_folder("metadata.json"), REFUSED, "metadata.json is a folder"),
    Case(
        "metadata_symlinked_outside_the_dataset",
        _move_and_link("metadata.json", lambda s: s.outside / "metadata.json"),
        REFUSED,
        "outside the dataset",
    ),
    Case("missing_fps", _del_meta("fps"), REFUSED, "lacks required fields ['fps']"),
    Case("missing_num_steps", _del_meta("num_steps"), REFUSED, "lacks required fields ['num_steps']"),
    Case("missing_seed", _del_meta("seed"), REFUSED, "lacks required fields ['seed']"),
    Case("num_steps_a_string", _set_meta("num_steps", "lots"), REFUSED, "field 'num_steps' must be an int"),
    Case("num_steps_null", _set_meta("num_steps", None), REFUSED, "field 'num_steps' must be an int"),
    Case("num_steps_fractional", _set_meta("num_steps", 10.5), REFUSED, "field 'num_steps' must be an int"),
    Case("num_steps_a_whole_float", _set_meta("num_steps", 10.0), REFUSED, "got 10.0 (float)"),
    Case("num_steps_a_bool", _set_meta("num_steps", True), REFUSED, "got True (bool)"),
    Case(
        "num_steps_negative", _set_meta("num_steps", -10), REFUSED, "field 'num_steps' must be an int from 1"
    ),
    Case(
        "num_steps_absurd", _set_meta("num_steps", 10**9), REFUSED, "field 'num_steps' must be an int from 1"
    ),
    Case(
        "num_steps_one_too_many",
        _set_meta("num_steps", 11),
        REFUSED,
        "metadata says 11 steps but streams hold 10",
    ),
    Case(
        "num_steps_one_too_few",
        _set_meta("num_steps", 9),
        REFUSED,
        "metadata says 9 steps but streams hold 10",
    ),
    Case("fps_a_string", _set_meta("fps", "ten"), REFUSED, "field 'fps' must be a positive finite number"),
    Case("fps_zero", _set_meta("fps", 0), REFUSED, "field 'fps' must be a positive finite number"),
    Case("fps_nan", _set_meta("fps", float("nan")), REFUSED, "field 'fps' must be a positive finite number"),
    Case("camera_width_a_string", _set_meta("cameras.0.width", "wide"), REFUSED, "field 'cameras[0].width'"),
    Case("camera_height_a_float", _set_meta("cameras.0.height", 24.0), REFUSED, "field 'cameras[0].height'"),
    Case("cameras_not_a_list", _set_meta("cameras", {"front": 1}), REFUSED, "field 'cameras' must be a list"),
    Case(
        "camera_not_an_object",
        _set_meta("cameras.0", "overhead"),
        REFUSED,
        "field 'cameras[0]' must be a camera",
    ),
    Case("seed_a_string", _set_meta("seed", "abc"), REFUSED, "field 'seed' must be a 64-bit int or null"),
    Case("seed_too_large_for_int64", _set_meta("seed", 2**64), REFUSED, "field 'seed'"),
    Case("seed_null_on_a_real_robot", _set_meta("seed", None), ACCEPTED),
    Case("extra_free_text", _set_meta("extra", "free text"), REFUSED, "field 'extra' must be an object"),
    Case("extra_null", _set_meta("extra", None), ACCEPTED),
    Case("extra_mode_a_string", _set_meta("extra.mode", "left-first"), REFUSED, "field 'extra.mode' must be"),
    Case(
        "extra_outcome_a_string", _set_meta("extra.outcome", "pushed both"), REFUSED, "field 'extra.outcome'"
    ),
    Case(
        "extra_outcome_score_a_string",
        _set_meta("extra.outcome", {"score": "high"}),
        REFUSED,
        "field 'extra.outcome.score'",
    ),
    Case("state_names_a_string", _set_meta("state_names", "x y z"), REFUSED, "field 'state_names'"),
    Case("env_id_a_number", _set_meta("env_id", 5), REFUSED, "field 'env_id' must be a string"),
    Case(
        "schema_version_unknown",
        _set_meta("schema_version", "0.3"),
        REFUSED,
        "unsupported schema_version '0.3'",
    ),
    Case(
        "schema_version_a_number",
        _set_meta("schema_version", 1.0),
        REFUSED,
        "field 'schema_version' must be a string",
    ),
    Case("unknown_metadata_field", _set_meta("operator", "alice"), ACCEPTED),
    # folders and cameras
    Case("empty_episode_folder", _empty_folder, REFUSED, "empty episode folder"),
    Case("episode_folder_symlinked_outside", _move_episode_outside, REFUSED, "episode folder"),
    Case(
        "stray_folder_in_the_dataset_root", _stray_root_folder, REFUSED, "missing metadata.json", episode=-1
    ),
    Case(
        "missing_camera",
        _drop_camera,
        REFUSED,
        "cameras ['overhead'] differs from ['front', 'overhead']",
        cross_episode=True,
    ),
    Case(
        "missing_required_camera",
        _drop_camera,
        REFUSED,
        "camera 'front' is missing",
        config={"required_cameras": ("overhead", "front")},
    ),
    Case(
        "extra_camera",
        _add_camera(TARGET),
        REFUSED,
        "cameras ['front', 'overhead', 'side'] differs",
        cross_episode=True,
    ),
    Case(
        "extra_camera_in_the_first_episode",
        _add_camera(0),
        REFUSED,
        "cameras ['front', 'overhead', 'side'] differs",
        episode=0,
        cross_episode=True,
    ),
    Case(
        "duplicated_camera",
        _edit_meta(lambda m: m["cameras"].append(m["cameras"][0])),
        REFUSED,
        "camera 'overhead' twice",
    ),
    Case("reordered_cameras", _edit_meta(lambda m: m["cameras"].reverse()), ACCEPTED),
    Case("renamed_camera_file", _rename_camera_file("front_take2.mp4"), ACCEPTED),
    Case(
        "renamed_camera_file_beside_a_stale_copy",
        _rename_camera_file("front_take2.mp4", "episode_000001/front.mp4"),
        ACCEPTED,
        config={"workers": 2},
    ),
    Case(
        "renamed_camera_file_not_in_metadata",
        lambda s: (s.ep() / "front.mp4").rename(s.ep() / "front2.mp4"),
        REFUSED,
        "video file is missing",
    ),
    Case(
        "camera_file_absolute",
        _set_meta("cameras.1.file", "/tmp/front.mp4"),
        REFUSED,
        "field 'cameras[1].file' must be a file name in the episode folder",
    ),
    Case(
        "camera_file_climbing_out",
        _set_meta("cameras.1.file", "../episode_000001/front.mp4"),
        REFUSED,
        "field 'cameras[1].file' must be a file name in the episode folder",
    ),
    Case(
        "state_size_differs_in_one_episode",
        _resize("state", 20),
        REFUSED,
        "state size 20 differs from 16",
        cross_episode=True,
    ),
    Case(
        "state_size_differs_in_the_first_episode",
        _resize("state", 20, episode=0),
        REFUSED,
        "state size 20 differs from 16",
        episode=0,
        cross_episode=True,
    ),
    Case(
        "action_size_differs_in_one_episode",
        _resize("action", 3),
        REFUSED,
        "action size 3 differs from 2",
        cross_episode=True,
    ),
    Case("stray_files_and_folders", _stray_files, ACCEPTED),
    Case("unicode_episode_name", _rename_episode("épisode_000002_✓"), ACCEPTED),
    Case("space_in_episode_name", _rename_episode("episode 000002 (retake)"), ACCEPTED),
    Case("newline_in_episode_name", _rename_episode("episode_000002\nretake"), ACCEPTED),
]


# --------------------------------------------------------------------------- checks


def _expected_names(root: Path) -> list[str]:
    return sorted(p.name for p in root.iterdir() if p.is_dir() and not p.name.startswith("."))


def assert_tables_hold_the_files(steps, episodes, root: Path, names: list[str]) -> None:
    """The tables hold exactly the episodes `names`, with the streams and videos their files hold."""
    assert episodes.column("episode_name").to_pylist() == names
    first_row = episodes.column("first_row").to_pylist()
    lengths = episodes.column("length").to_pylist()
    state, action = column_to_numpy(steps, "state"), column_to_numpy(steps, "action")
    timestamp = steps.column("timestamp").to_numpy()
    cameras = [c[: -len("_video")] for c in steps.column_names if c.endswith("_video")]
    for i, name in enumerate(names):
        rows = slice(first_row[i], first_row[i] + lengths[i])
        with np.load(root / name / "streams.npz") as z:
            np.testing.assert_array_equal(state[rows], z["state"].astype(np.float32))
            np.testing.assert_array_equal(action[rows], z["action"].astype(np.float32))
            np.testing.assert_array_equal(timestamp[rows], z["timestamp"])
        meta = _meta(root / name)
        assert episodes.column("seed")[i].as_py() == meta["seed"]
        files = _camera_files(root / name)
        assert sorted(cameras) == sorted(files)
        for camera in cameras:
            assert set(steps.column(f"{camera}_video").to_pylist()[rows]) == {f"{name}/{files[camera]}"}
    for camera in cameras:  # the references lead to the frames of the files metadata names
        expected = np.concatenate([read_video(root / n / _camera_files(root / n)[camera]) for n in names])
        np.testing.assert_array_equal(load_camera_frames(steps, root, camera), expected)


def _camera_files(ep: Path) -> dict[str, str]:
    return {c["name"]: c["file"] for c in _meta(ep)["cameras"]}


def _allowed_roots(case: Case, site: Site) -> tuple[str, ...]:
    return tuple(str(site.outside) if r == "<outside>" else r for r in case.config.get("allowed_roots", ()))


def _config(case: Case, site: Site, **overrides) -> IngestConfig:
    values = {"workers": 1, **case.config, **overrides}
    if "allowed_roots" in values:
        values["allowed_roots"] = _allowed_roots(case, site)
    return IngestConfig(**values)


def _ingest_and_write(root: Path, config: IngestConfig, tables: Path) -> None:
    """What the ingest node and its datasets do: build the tables, then (only then) write them."""
    result = ingest_recordings(root, config)
    write_play_tables(
        PlayTables(result.steps, result.episodes, {"bad_episodes": result.bad_episodes}), tables
    )


@pytest.fixture(scope="module")
def good_tables(synthetic_dataset_template):
    result = ingest_recordings(synthetic_dataset_template, IngestConfig(workers=1))
    return result.steps, result.episodes


@pytest.fixture
def site(tmp_path, synthetic_dataset_template) -> Site:
    project = tmp_path / "project"
    root = project / "data" / "raw"
    shutil.copytree(synthetic_dataset_template, root, symlinks=True)
    (tmp_path / "outside").mkdir()
    return Site(root, tmp_path / "outside", project)


@pytest.mark.parametrize("case", CASES, ids=lambda c: c.name)
def test_bad_input_matrix(case: Case, site: Site, good_tables, tmp_path):
    case.damage(site)
    outcome = OUTCOMES.setdefault(case.name, {"expect_refused": case.expect == REFUSED})
    names = _expected_names(site.root)

    if case.expect == ACCEPTED:
        result = ingest_recordings(site.root, _config(case, site))
        outcome["accepted"] = True
        assert result.bad_episodes == []
        write_play_tables(PlayTables(result.steps, result.episodes), tmp_path / "tables")
        published = read_play_tables(tmp_path / "tables")
        steps, episodes = published.steps, published.episodes
        assert_tables_hold_the_files(steps, episodes, site.root, names)  # names round-trip through Parquet
        return

    blamed = names[case.episode]
    tables = tmp_path / "tables"
    write_play_tables(PlayTables(*good_tables), tables)
    before = files_under(tables)
    try:
        _ingest_and_write(site.root, _config(case, site), tables)
        outcome["accepted"] = True
    except RecordingError as err:
        outcome["named"] = (
            err.episode_dir.name == blamed and blamed in str(err) and case.problem in err.problem
        )
        if not outcome["named"]:
            pytest.fail(f"expected {blamed!r} and {case.problem!r}, got: {err}")
    finally:
        outcome["outputs_changed"] = files_under(tables) != before
    assert not outcome.get("accepted"), "a bad episode was accepted"
    assert not outcome["outputs_changed"]

    if not case.cross_episode:
        extra_roots = {"allowed_roots": _allowed_roots(case, site)} if "allowed_roots" in case.config else {}
        with pytest.raises(RecordingError, match=blamed):
            read_episode(
                site.root / blamed, required_cameras=list(_config(case, site).required_cameras), **extra_roots
            )

    result = ingest_recordings(site.root, _config(case, site, skip_bad_episodes=True))
    assert [b["episode"] for b in result.bad_episodes] == [blamed]
    assert case.problem in result.bad_episodes[0]["problem"]
    assert_tables_hold_the_files(result.steps, result.episodes, site.root, [n for n in names if n != blamed])
    outcome["skipped"] = True


def test_matrix_summary():
    """Counts for the record (`pytest -s`); runs after the matrix, in file order."""
    if len(OUTCOMES) < len(CASES):
        pytest.skip("run the whole matrix to count it")
    refused = [o for o in OUTCOMES.values() if o["expect_refused"]]
    counts = {
        "cases tried": len(OUTCOMES),
        "refused with a named error": sum(bool(o.get("named")) for o in refused),
        "skipped correctly in skip mode": sum(bool(o.get("skipped")) for o in refused),
        "accepted (as they should be)": sum(
            bool(o.get("accepted")) for o in OUTCOMES.values() if not o["expect_refused"]
        ),
        "accepted wrongly": sum(bool(o.get("accepted")) for o in refused),
        "outputs changed by a refused run": sum(bool(o.get("outputs_changed")) for o in refused),
    }
    print("\nbad-input matrix: " + ", ".join(f"{k}: {v}" for k, v in counts.items()))
    assert counts["accepted wrongly"] == 0 and counts["outputs changed by a refused run"] == 0
    assert counts["refused with a named error"] == counts["skipped correctly in skip mode"] == len(refused)


# --------------------------------------------------------------------------- beyond the matrix


def test_skip_bad_episodes_leaves_them_out_and_reports_them(synthetic_dataset):
    front = synthetic_dataset / "episode_000001" / "front.mp4"
    front.write_bytes(front.read_bytes()[: front.stat().st_size // 2])
    (synthetic_dataset / "episode_000003" / "metadata.json").unlink()
    result = ingest_recordings(synthetic_dataset, IngestConfig(workers=2, skip_bad_episodes=True))
    assert result.episodes.column("episode_name").to_pylist() == ["episode_000000", "episode_000002"]
    assert [b["episode"] for b in result.bad_episodes] == ["episode_000001", "episode_000003"]
    assert result.metrics()["bad_episodes"] == 2


def test_a_tie_keeps_the_first_episode_as_the_reference(tmp_path):
    from tests.conftest import write_synthetic_episode

    write_synthetic_episode(tmp_path / "raw", "episode_000000", cameras=("overhead", "front"))
    write_synthetic_episode(tmp_path / "raw", "episode_000001", cameras=("overhead",), seed=1)
    with pytest.raises(RecordingError, match=r"episode_000001.*cameras \['overhead'\] differs"):
        ingest_recordings(tmp_path / "raw", IngestConfig(workers=1))


def test_ingest_workers_die_with_their_parent(synthetic_dataset, monkeypatch):
    """The pool is made the project's way (processes.py), so a killed `kedro run` leaves no workers."""
    from cbet_pipeline.data import ingest
    from cbet_pipeline.processes import die_with_parent

    made = {}
    real_pool = ingest.ProcessPoolExecutor

    def recording_pool(*args, **kwargs):
        made.update(kwargs)
        return real_pool(*args, **kwargs)

    monkeypatch.setattr(ingest, "ProcessPoolExecutor", recording_pool)
    ingest_recordings(synthetic_dataset, IngestConfig(workers=2))
    assert made["initializer"] is die_with_parent
    assert made["mp_context"].get_start_method() == "spawn"


def test_missing_camera_is_a_clear_error(tmp_path):
    from tests.conftest import write_synthetic_episode

    write_synthetic_episode(tmp_path / "raw", cameras=("overhead",))
    with pytest.raises(RecordingError, match="camera 'front' is missing"):
        ingest_recordings(tmp_path / "raw", IngestConfig(workers=1, required_cameras=("overhead", "front")))


def test_empty_dataset_is_a_clear_error(tmp_path):
    (tmp_path / "raw").mkdir()
    with pytest.raises(RecordingError, match="no episode folders"):
        ingest_recordings(tmp_path / "raw", IngestConfig(workers=1))


def test_dataset_symlinked_into_a_dvc_repository_may_link_into_its_cache(
    tmp_path, synthetic_dataset_template
):
    """data/01_raw/<dataset> may itself be a symlink; the cache of the repository that holds the link counts."""
    repo = tmp_path / "repo"
    (repo / ".dvc" / "cache").mkdir(parents=True)
    real = tmp_path / "big-disk" / "raw"
    shutil.copytree(synthetic_dataset_template, real)
    (repo / "data").mkdir()
    (repo / "data" / "raw").symlink_to(real)
    video = real / "episode_000001" / "front.mp4"
    shutil.move(video, repo / ".dvc" / "cache" / "ab12")
    os.symlink(repo / ".dvc" / "cache" / "ab12", video)
    result = ingest_recordings(repo / "data" / "raw", IngestConfig(workers=1))
    assert result.episodes.num_rows == 4
