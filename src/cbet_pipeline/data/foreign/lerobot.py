"""LeRobot v3.0 dataset folders (lerobot >= 0.4; the layout of lerobot 0.5's writer), read and
written with pyarrow and PyAV: lerobot itself does not install beside this project's pins.

    meta/info.json                                   codebase_version "v3.0", fps, features, paths
    meta/stats.json                                  per feature: min max mean std count q01..q99
    meta/tasks.parquet                               task_index, indexed by the task string ("task")
    meta/episodes/chunk-000/file-000.parquet         one row per episode: tasks, length, where its
                                                     rows are (data/chunk_index, data/file_index,
                                                     dataset_from_index, dataset_to_index), where
                                                     its frames are (videos/<key>/chunk_index,
                                                     file_index, from_timestamp, to_timestamp),
                                                     stats/...
    data/chunk-000/file-000.parquet                  one row per frame, many episodes per file:
                                                     the features + timestamp, frame_index,
                                                     episode_index, index, task_index
    videos/<key>/chunk-000/file-000.mp4              one camera's frames, many episodes per file,
                                                     episode after episode

An episode's frame k of camera <key> is the frame at from_timestamp + k / fps of its file:
frame number round(from_timestamp * fps) + k, which the steps table carries as
`<camera>_frame`. Our metadata (seed, splits, tasks in order) rides in an extra episodes
column, `cbet_metadata` (JSON), which lerobot ignores.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.compute as pc
import pyarrow.parquet as pq

from cbet_pipeline.data.foreign.base import (
    ImportedEpisodes,
    ImportedVideo,
    exported_metadata,
    imported_episode,
    inside_source,
    is_positive_number,
    saved_metadata,
)
from cbet_pipeline.data.frames import camera_columns, iter_episode_frames
from cbet_pipeline.data.tables import column_to_numpy
from cbet_pipeline.files import new_stage, publish_directory
from cbet_pipeline.recording import DatasetFileError, VideoError, VideoWriter, check_video
from cbet_pipeline.recording.video import TIMESTAMP_TOLERANCE_S

FORMAT = "lerobot"
CODEBASE_VERSION = "v3.0"
INFO, STATS, TASKS, EPISODES_DIR = "meta/info.json", "meta/stats.json", "meta/tasks.parquet", "meta/episodes"
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
VIDEO_PATH = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
EPISODES_PATH = "meta/episodes/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
DEFAULT_FEATURES = {
    "timestamp": {"dtype": "float32", "shape": [1], "names": None},
    **{
        k: {"dtype": "int64", "shape": [1], "names": None}
        for k in ("frame_index", "episode_index", "index", "task_index")
    },
}
QUANTILES = (0.01, 0.10, 0.50, 0.90, 0.99)
OUR_METADATA = "cbet_metadata"
EPISODE_COLUMNS = (
    "episode_index",
    "length",
    "data/chunk_index",
    "data/file_index",
)  # what the reader needs of meta/episodes
V21_ADVICE = ("this is the older v2.x layout (one parquet per episode, meta/episodes.jsonl); convert it with lerobot "
              "first: python -m lerobot.datasets.v30.convert_dataset_v21_to_v30 --repo-id=<id> (lerobot 0.4 to 0.5.0; "
              "lerobot.scripts.convert_dataset_v21_to_v30 from 0.5.1)")  # fmt: skip


@dataclass(frozen=True)
class LeRobotConfig:
    state_key: str = "observation.state"  # the LeRobot features that are our state and action
    action_key: str = "action"
    env_id: str | None = None  # None: the dataset's robot_type
    # camera -> its video feature ("observation.images.<cam>")
    camera_keys: dict[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class LeRobotVideoConfig:
    """How an export encodes its cameras. The default is lerobot's own (AV1 in yuv420p, a
    keyframe every 2 frames, crf 30): lossy, 34.1 dB PSNR on block push's 96 px frames
    (docs/formats.md). `codec: libx264rgb` with `crf: 0` is lossless H.264 (4:4:4 RGB)."""

    codec: str = "libsvtav1"  # libsvtav1, libx264 (yuv420p H.264), libx264rgb (RGB H.264)
    crf: int = 30
    gop: int = 2
    preset: str | None = "12"  # libsvtav1's speed preset (lerobot's); x264's, e.g. "ultrafast"
    video_files_size_in_mb: int = (
        200  # a file that reaches this size is closed; the next episode starts another
    )


CODEC_NAMES = {"libsvtav1": "av1", "libx264": "h264", "libx264rgb": "h264"}  # info.json's video.codec


def _stats(values: np.ndarray) -> dict[str, list]:
    values = values.astype(np.float64)
    out = {"min": values.min(0), "max": values.max(0), "mean": values.mean(0), "std": values.std(0)}
    out.update({f"q{int(q * 100):02d}": np.quantile(values, q, axis=0) for q in QUANTILES})
    return {**{k: v.tolist() for k, v in out.items()}, "count": [len(values)]}


def _task_of(meta: dict) -> str:
    extra = meta.get("extra") or {}
    if extra.get("tasks_completed"):
        return ", ".join(extra["tasks_completed"])
    return str(extra.get("mode_name") or "play")


def _image_stats(frames: np.ndarray) -> dict[str, list]:
    """lerobot's per-channel stats of an episode's frames, [3, 1, 1] in [0, 1], over the frames
    it samples (all below 100, else about n ** 0.75 evenly spaced, 100 to 10,000). The std is
    the true one (lerobot 0.4 and 0.5 overflow uint8 squares and store 0). Computed exactly
    from each channel's 256-bin histogram: np.quantile over the pixels is 40x slower."""
    n = len(frames)
    count = n if n < 100 else int(np.clip(n**0.75, 100, 10_000))
    sampled = frames[np.round(np.linspace(0, n - 1, count)).astype(np.int64)].reshape(-1, 3)
    # [3, 256]
    hist = np.stack([np.bincount(sampled[:, c], minlength=256) for c in range(3)]).astype(np.float64)
    levels = np.arange(256) / 255.0
    total = hist.sum(1)
    mean = hist @ levels / total
    out = {"min": levels[np.argmax(hist > 0, 1)], "max": levels[255 - np.argmax(hist[:, ::-1] > 0, 1)], "mean": mean,
           "std": np.sqrt(np.maximum(hist @ levels**2 / total - mean**2, 0.0))}  # fmt: skip
    below = np.cumsum(hist, 1)  # pixels at or below each level
    for q in QUANTILES:
        position = q * (total - 1)  # np.quantile's linear rule on the sorted pixels
        lo = np.floor(position)
        # sorted[lo], sorted[lo + 1]
        at = [np.searchsorted(below[c], [lo[c] + 1, lo[c] + 2]) for c in range(3)]
        values = levels[np.minimum(np.array(at), 255)]
        out[f"q{int(q * 100):02d}"] = values[:, 0] + (position - lo) * (values[:, 1] - values[:, 0])
    return {**{k: [[[float(x)]] for x in v] for k, v in out.items()}, "count": [count]}


def _write_videos(stage: Path, steps: pa.Table, raw_root: Path, camera: str, lengths: np.ndarray, fps: float,
                  video: LeRobotVideoConfig) -> tuple[dict[str, list], dict]:  # fmt: skip
    """One camera's frames, episode after episode, into videos/<key>/chunk-000/file-*.mp4: the
    episodes' video columns and stats, and the feature's info.json entry."""
    key = f"observation.images.{camera}"
    rows: dict[str, list] = {
        f"videos/{key}/{c}": [] for c in ("chunk_index", "file_index", "from_timestamp", "to_timestamp")
    }
    stats: list[dict] = []
    writer: VideoWriter | None = None
    file_index, shape = 0, None
    frames_of = iter_episode_frames(steps, raw_root, camera)
    try:
        for length in lengths:
            parts = []
            while sum(len(p) for p in parts) < length:
                parts.append(next(frames_of)[1])
            frames = np.concatenate(parts)
            if writer is not None and writer.path.stat().st_size >= video.video_files_size_in_mb * 2**20:
                writer.close()
                writer, file_index = None, file_index + 1
            if writer is None:
                path = _make(stage / VIDEO_PATH.format(video_key=key, chunk_index=0, file_index=file_index))
                shape = frames.shape[1:]
                writer = VideoWriter(path, shape[1], shape[0], fps, codec=video.codec, crf=video.crf,
                                     preset=video.preset, gop=video.gop)  # fmt: skip
            start = writer.frames_written
            for frame in frames:
                writer.write(frame)
            rows[f"videos/{key}/chunk_index"].append(0)
            rows[f"videos/{key}/file_index"].append(file_index)
            rows[f"videos/{key}/from_timestamp"].append(start / fps)
            rows[f"videos/{key}/to_timestamp"].append((start + length) / fps)
            stats.append(_image_stats(frames))
    finally:
        if writer is not None:
            writer.close()
    for stat in stats[0]:
        rows[f"stats/{key}/{stat}"] = [s[stat] for s in stats]
    pix_fmt = "gbrp" if video.codec == "libx264rgb" else "yuv420p"
    feature = {"dtype": "video", "shape": [int(shape[0]), int(shape[1]), 3], "names": ["height", "width", "channels"],
               "info": {"video.height": int(shape[0]), "video.width": int(shape[1]),
                        "video.codec": CODEC_NAMES.get(video.codec, video.codec), "video.pix_fmt": pix_fmt,
                        "video.is_depth_map": False, "video.fps": fps, "video.channels": 3, "has_audio": False}}  # fmt: skip
    return rows, feature


def _pooled_image_stats(per_episode: list[dict]) -> dict[str, list]:
    """The dataset's stats of one camera from its episodes' (count-weighted, as lerobot's
    aggregate_stats; quantiles as the count-weighted mean of the episodes')."""
    counts = np.array([s["count"][0] for s in per_episode], np.float64)
    w = counts / counts.sum()
    arrays = {k: np.array([s[k] for s in per_episode], np.float64) for k in per_episode[0] if k != "count"}
    mean = np.tensordot(w, arrays["mean"], 1)
    var = np.tensordot(w, arrays["std"] ** 2 + (arrays["mean"] - mean) ** 2, 1)
    out = {k: np.tensordot(w, v, 1) for k, v in arrays.items() if k.startswith("q")}
    out.update(min=arrays["min"].min(0), max=arrays["max"].max(0), mean=mean, std=np.sqrt(var))
    return {**{k: v.tolist() for k, v in out.items()}, "count": [int(counts.sum())]}


def write_lerobot(steps: pa.Table, episodes: pa.Table, folder: str | Path, state_names: list[str] | None = None,
                  action_names: list[str] | None = None, robot_type: str | None = None,
                  raw_root: str | Path | None = None, video: LeRobotVideoConfig = LeRobotVideoConfig()) -> Path:  # fmt: skip
    """Our tables as a LeRobot v3.0 folder (states, actions and, given the `raw_root` the
    steps table's videos are in, every camera as `observation.images.<camera>`), published
    whole: built in a hidden sibling, then renamed into place."""
    folder = Path(folder)
    cameras = camera_columns(steps) if raw_root is not None else []
    lengths = episodes.column("length").to_numpy().astype(np.int64)
    first = episodes.column("first_row").to_numpy().astype(np.int64)
    metas = exported_metadata(episodes, tuple(cameras))
    fps = float(metas[0]["fps"])
    if any(float(m["fps"]) != fps for m in metas):
        raise ValueError("LeRobot has one fps per dataset; these episodes have several")
    order = np.concatenate([np.arange(f, f + n) for f, n in zip(first, lengths)])  # rows, episode by episode
    in_order = steps.take(pa.array(order))
    state, action = column_to_numpy(in_order, "state"), column_to_numpy(in_order, "action")
    episode_index = np.repeat(np.arange(len(lengths), dtype=np.int64), lengths)
    frame_index = np.concatenate([np.arange(n, dtype=np.int64) for n in lengths])
    tasks = sorted({_task_of(m) for m in metas}, key=[_task_of(m) for m in metas].index)
    task_index = np.repeat(np.array([tasks.index(_task_of(m)) for m in metas], np.int64), lengths)
    timestamp = (frame_index / fps).astype(np.float32)
    columns = {
        "observation.state": pa.FixedSizeListArray.from_arrays(pa.array(state.reshape(-1)), state.shape[1]),
        "action": pa.FixedSizeListArray.from_arrays(pa.array(action.reshape(-1)), action.shape[1]),
        "timestamp": pa.array(timestamp), "frame_index": pa.array(frame_index),
        "episode_index": pa.array(episode_index), "index": pa.array(np.arange(len(frame_index), dtype=np.int64)),
        "task_index": pa.array(task_index),
    }  # fmt: skip
    ends = np.cumsum(lengths)
    per_feature = {"observation.state": state, "action": action, "timestamp": timestamp[:, None],
                   "frame_index": frame_index[:, None], "episode_index": episode_index[:, None],
                   "index": np.arange(len(frame_index))[:, None], "task_index": task_index[:, None]}  # fmt: skip
    episode_rows: dict[str, list] = {
        "episode_index": list(range(len(lengths))),
        "tasks": [[_task_of(m)] for m in metas],
        "length": lengths.tolist(),
        "data/chunk_index": [0] * len(lengths),
        "data/file_index": [0] * len(lengths),
        "dataset_from_index": (ends - lengths).tolist(),
        "dataset_to_index": ends.tolist(),
    }
    for key, values in per_feature.items():
        stats = [_stats(values[e - n : e]) for e, n in zip(ends, lengths)]
        for stat in stats[0]:
            episode_rows[f"stats/{key}/{stat}"] = [s[stat] for s in stats]
    features = {
        "observation.state": {"dtype": "float32", "shape": [state.shape[1]], "names": state_names},
        "action": {"dtype": "float32", "shape": [action.shape[1]], "names": action_names},
    }
    dataset_stats = {k: _stats(v) for k, v in per_feature.items()}
    stage = new_stage(folder)
    try:
        (stage / "meta").mkdir()
        for camera in cameras:
            rows, feature = _write_videos(stage, in_order, Path(raw_root), camera, lengths, fps, video)
            episode_rows.update(rows)
            key = f"observation.images.{camera}"
            features[key] = feature
            dataset_stats[key] = _pooled_image_stats([
                {k[len(f"stats/{key}/"):]: v[i] for k, v in rows.items() if k.startswith(f"stats/{key}/")}
                for i in range(len(lengths))])  # fmt: skip
        features.update(DEFAULT_FEATURES)
        episode_rows["meta/episodes/chunk_index"] = [0] * len(lengths)
        episode_rows["meta/episodes/file_index"] = [0] * len(lengths)
        episode_rows[OUR_METADATA] = [json.dumps(m, sort_keys=True) for m in metas]
        info = {"codebase_version": CODEBASE_VERSION, "robot_type": robot_type or metas[0].get("env_id"),
                "total_episodes": len(lengths), "total_frames": int(lengths.sum()), "total_tasks": len(tasks),
                "chunks_size": 1000, "data_files_size_in_mb": 100,
                "video_files_size_in_mb": video.video_files_size_in_mb, "fps": fps,
                "splits": {"train": f"0:{len(lengths)}"}, "data_path": DATA_PATH,
                "video_path": VIDEO_PATH if cameras else None, "features": features}  # fmt: skip
        pq.write_table(pa.table(columns), _make(stage / DATA_PATH.format(chunk_index=0, file_index=0)),
                       compression="snappy")  # fmt: skip
        pq.write_table(pa.table(episode_rows), _make(stage / EPISODES_PATH.format(chunk_index=0, file_index=0)),
                       compression="snappy")  # fmt: skip
        pd.DataFrame({"task_index": np.arange(len(tasks), dtype=np.int64)},
                     index=pd.Index(tasks, name="task")).to_parquet(stage / TASKS)  # fmt: skip
        (stage / INFO).write_text(json.dumps(info, indent=4))
        (stage / STATS).write_text(json.dumps(dataset_stats, indent=4))
        publish_directory(stage, folder)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    return folder


def _vectors(table: pa.Table, key: str, where: Path) -> np.ndarray:
    """A vector feature [rows, n], stored as a fixed-size list (lerobot's writer) or a list."""
    column = table.column(key).combine_chunks()
    if column.null_count:
        row = int(np.flatnonzero(column.is_null().to_numpy(zero_copy_only=False))[0])
        raise DatasetFileError(
            where, f"column {key!r} has {column.null_count} null rows (first at row {row})"
        )
    if pa.types.is_fixed_size_list(column.type):
        return column_to_numpy(table, key)
    if pa.types.is_list(column.type) or pa.types.is_large_list(column.type):
        sizes = set(pc.list_value_length(column).to_pylist())
        if len(sizes) != 1:
            raise DatasetFileError(where, f"column {key!r} has rows of different lengths {sorted(sizes)[:5]}")
        return column.flatten().to_numpy(zero_copy_only=False).reshape(len(column), sizes.pop())
    raise DatasetFileError(where, f"column {key!r} is {column.type}, not a vector per frame")


def _make(path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    return path


def _read_info(folder: Path) -> dict:
    path = inside_source(folder, INFO)
    if not path.is_file():
        if (folder / "meta/episodes.jsonl").is_file():
            raise DatasetFileError(path, f"missing; {V21_ADVICE}")
        raise DatasetFileError(path, "missing: a LeRobot dataset folder has meta/info.json")
    try:
        info = json.loads(path.read_text())
    except (ValueError, UnicodeDecodeError) as err:
        raise DatasetFileError(path, f"not JSON ({err})") from err
    version = info.get("codebase_version") if isinstance(info, dict) else None
    if not isinstance(version, str):
        raise DatasetFileError(path, 'has no codebase_version (LeRobot v3.x datasets say "v3.0")')
    if version.startswith("v2"):
        raise DatasetFileError(path, f"codebase_version {version!r}: {V21_ADVICE}")
    if not version.startswith("v3."):
        raise DatasetFileError(
            path, f"codebase_version {version!r} is not supported (this reader reads v3.x)"
        )
    for key in ("fps", "features", "total_episodes", "total_frames"):
        if key not in info:
            raise DatasetFileError(path, f"has no {key!r}")
    fps = info["fps"]
    if not is_positive_number(fps):
        raise DatasetFileError(path, f"fps must be a positive number, got {fps!r}")
    for key in ("total_episodes", "total_frames"):
        if not isinstance(info[key], int) or isinstance(info[key], bool) or info[key] < 0:
            raise DatasetFileError(path, f"{key} must be a count (an integer >= 0), got {info[key]!r}")
    if not isinstance(info["features"], dict):
        raise DatasetFileError(path, f"features must be a JSON object, got {type(info['features']).__name__}")
    return info


def _read_parquets(folder: Path, pattern: str, what: str) -> list[tuple[Path, pa.Table]]:
    files = sorted(folder.glob(pattern))
    if not files:
        raise DatasetFileError(folder / pattern, f"no {what} files")
    out = []
    for path in files:
        inside_source(folder, path.relative_to(folder), f"{what} file")
        try:
            out.append((path, pq.read_table(path)))
        except (pa.ArrowException, OSError) as err:
            raise DatasetFileError(path, f"unreadable parquet ({err})") from err
    return out


def read_lerobot(folder: str | Path, config: LeRobotConfig = LeRobotConfig()) -> ImportedEpisodes:
    """Every episode of a LeRobot v3 folder (states and actions), validated; raises
    RecordingError naming the file and the problem."""
    folder = Path(folder)
    info = _read_info(folder)
    fps = float(info["fps"])
    for key in (config.state_key, config.action_key, *config.camera_keys.values()):
        if key not in info["features"]:
            raise DatasetFileError(folder / INFO, f"the mapping names feature {key!r}, which this dataset lacks; it "
                                                f"has {sorted(info['features'])}")  # fmt: skip
    for camera, key in config.camera_keys.items():
        if info["features"][key].get("dtype") != "video":
            raise DatasetFileError(folder / INFO, f"feature {key!r} (camera {camera!r}) is "
                                                f"{info['features'][key].get('dtype')!r}, not 'video': images stored in "
                                                "the parquet files are not read")  # fmt: skip
        if not info.get("video_path"):
            raise DatasetFileError(
                folder / INFO, f"has no video_path, yet camera {camera!r} maps to video {key!r}"
            )
    episode_tables = _read_parquets(folder, "meta/episodes/chunk-*/file-*.parquet", "episode index")
    for path, table in episode_tables:
        if missing := sorted(set(EPISODE_COLUMNS) - set(table.column_names)):
            raise DatasetFileError(path, f"has no column(s) {missing}")
    try:
        index = pa.concat_tables([t for _, t in episode_tables], promote_options="permissive").to_pylist()
    except pa.ArrowException as err:
        raise DatasetFileError(folder / EPISODES_DIR, f"its files' columns do not agree ({err})") from err
    for row in index:
        if nulls := [c for c in EPISODE_COLUMNS if row[c] is None]:
            raise DatasetFileError(folder / EPISODES_DIR, f"episode {row['episode_index']} has null {nulls}")
    index.sort(key=lambda e: e["episode_index"])
    data = {}
    for path, table in _read_parquets(folder, "data/chunk-*/file-*.parquet", "data"):
        missing = {config.state_key, config.action_key, "episode_index", "frame_index", "timestamp"} - set(
            table.column_names
        )
        if missing:
            raise DatasetFileError(path, f"has no column(s) {sorted(missing)}")
        data[path.relative_to(folder).as_posix()] = table
    if info["total_episodes"] != len(index) or info["total_frames"] != sum(t.num_rows for t in data.values()):
        raise DatasetFileError(folder / INFO, f"says {info['total_episodes']} episodes and {info['total_frames']} frames; "
                                            f"the files hold {len(index)} and "
                                            f"{sum(t.num_rows for t in data.values())}")  # fmt: skip
    episodes = []
    for row in index:
        e = int(row["episode_index"])
        key = info.get("data_path", DATA_PATH).format(chunk_index=int(row["data/chunk_index"]),
                                                      file_index=int(row["data/file_index"]))  # fmt: skip
        inside_source(folder, key, f"episode {e}'s data file (info.json data_path)")
        if key not in data:
            raise DatasetFileError(folder / key, f"missing: episode {e}'s rows live there (meta/episodes)")
        table = data[key]
        rows = table.filter(pc.equal(table.column("episode_index"), e))
        if rows.num_rows != int(row["length"]):
            raise DatasetFileError(folder / key, f"episode {e} has {rows.num_rows} rows; meta/episodes says "
                                               f"{row['length']}")  # fmt: skip
        if (
            "dataset_to_index" in row
            and int(row["dataset_to_index"]) - int(row["dataset_from_index"]) != rows.num_rows
        ):
            raise DatasetFileError(folder / key, f"episode {e}: dataset_from_index..dataset_to_index spans "
                                               f"{int(row['dataset_to_index']) - int(row['dataset_from_index'])} rows, "
                                               f"the file has {rows.num_rows}")  # fmt: skip
        frame_index = rows.column("frame_index").to_numpy()
        if not np.array_equal(frame_index, np.arange(len(frame_index))):
            raise DatasetFileError(
                folder / key, f"episode {e}: frame_index is not 0..{len(frame_index) - 1} in order"
            )
        timestamp = rows.column("timestamp").to_numpy().astype(np.float64)
        late = np.abs(timestamp - frame_index / fps)
        if (late > TIMESTAMP_TOLERANCE_S).any():
            t = int(np.argmax(late))
            raise DatasetFileError(
                folder / key,
                f"episode {e}: frame {t} has timestamp {timestamp[t]:.6f} s, not "
                f"{t / fps:.6f} s at {fps:g} fps (frames must not be resampled)",
            )
        videos = [
            _episode_video(folder, info, row, camera, key, fps) for camera, key in config.camera_keys.items()
        ]
        saved = saved_metadata(row.get(OUR_METADATA), folder / EPISODES_DIR, f"episode {e}")
        name = saved.get("episode_name", f"episode_{e:06d}")
        extra = {
            **(saved.get("extra") or {}),
            "lerobot_episode_index": e,
            "lerobot_tasks": list(row.get("tasks") or []),
        }
        episodes.append(imported_episode(
            folder / name, _vectors(rows, config.state_key, folder / key), _vectors(rows, config.action_key, folder / key),
            env_id=saved.get("env_id", config.env_id or str(info.get("robot_type") or "unknown")), fps=fps,
            seed=saved.get("seed"), source=saved.get("source", f"{FORMAT}:{folder.name}"), extra=extra,
            timestamp=timestamp, what=f"{key} episode {e}", videos=videos))  # fmt: skip
    _check_video_files(folder, episodes, fps)
    return ImportedEpisodes(folder, FORMAT, episodes)


def _episode_video(folder: Path, info: dict, row: dict, camera: str, key: str, fps: float) -> ImportedVideo:
    """Where an episode's frames of `camera` are: the file its episodes row names, from the
    frame at `from_timestamp`, which must fall on a frame and span the episode's length."""
    e, length = int(row["episode_index"]), int(row["length"])
    columns = [f"videos/{key}/{c}" for c in ("chunk_index", "file_index", "from_timestamp", "to_timestamp")]
    if any(row.get(c) is None for c in columns):
        raise DatasetFileError(
            folder / EPISODES_DIR, f"episode {e} has no {[c for c in columns if row.get(c) is None]}"
        )
    file = info["video_path"].format(
        video_key=key, chunk_index=int(row[columns[0]]), file_index=int(row[columns[1]])
    )
    inside_source(folder, file, f"episode {e}'s {key} video (info.json video_path)")
    start, stop = float(row[columns[2]]), float(row[columns[3]])
    if not (np.isfinite(start) and np.isfinite(stop) and start >= 0):
        raise DatasetFileError(folder / file, f"episode {e}: from_timestamp {start} s / to_timestamp {stop} s (must be "
                                            "finite, from 0 s on)")  # fmt: skip
    first = int(round(start * fps))
    if abs(start - first / fps) > TIMESTAMP_TOLERANCE_S:
        raise DatasetFileError(folder / file, f"episode {e}: from_timestamp {start:.6f} s falls between frames at {fps:g} "
                                            "fps (frames are not resampled)")  # fmt: skip
    if abs((stop - start) - length / fps) > TIMESTAMP_TOLERANCE_S:
        raise DatasetFileError(
            folder / file,
            f"episode {e}: {key} spans {stop - start:.6f} s "
            f"({(stop - start) * fps:.2f} frames), the episode has {length} frames",
        )
    shape = info["features"][key].get("shape") or [None, None]
    return ImportedVideo(camera, file, first, width=int(shape[1]), height=int(shape[0]),
                         codec=str((info["features"][key].get("info") or {}).get("video.codec", "")))  # fmt: skip


def _check_video_files(folder: Path, episodes: list[dict], fps: float) -> None:
    """Each video file decodes into exactly the frames its episodes take, one after another,
    each of the feature's size and at k / fps."""
    spans: dict[str, list[tuple[int, int, str, tuple[int, int]]]] = {}
    for episode in episodes:
        n = len(episode["state"])
        for cam in episode["metadata"]["cameras"]:
            file, first = episode["camera_refs"][cam["name"]], episode["camera_offsets"][cam["name"]]
            spans.setdefault(file, []).append(
                (first, first + n, episode["path"], (cam["width"], cam["height"]))
            )
    for file, taken in spans.items():
        taken.sort()
        for (_, end, before, _), (start, _, after, _) in zip(taken, taken[1:]):
            if start < end:
                raise DatasetFileError(folder / file, f"episodes {Path(before).name} and {Path(after).name} share frames "
                                                    f"{start}..{end - 1}")  # fmt: skip
        try:
            check_video(folder / file, taken[-1][1], size=taken[0][3], fps=fps)
        except VideoError as err:
            problem = str(err).removeprefix(f"{folder / file}: ")  # the error names the file already
            raise DatasetFileError(
                folder / file, f"{problem} (meta/episodes: its episodes take {taken[-1][1]} frames)"
            ) from err
