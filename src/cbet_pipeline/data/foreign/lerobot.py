"""LeRobot v3.0 dataset folders (lerobot >= 0.4; the layout of lerobot 0.5's writer), read and
written with pyarrow: lerobot itself does not install beside this project's pins.

    meta/info.json                                   codebase_version "v3.0", fps, features, paths
    meta/stats.json                                  per feature: min max mean std count q01..q99
    meta/tasks.parquet                               task_index, indexed by the task string ("task")
    meta/episodes/chunk-000/file-000.parquet         one row per episode: tasks, length, where its
                                                     rows are (data/chunk_index, data/file_index,
                                                     dataset_from_index, dataset_to_index), stats/...
    data/chunk-000/file-000.parquet                  one row per frame, many episodes per file:
                                                     the features + timestamp, frame_index,
                                                     episode_index, index, task_index

Cameras (`videos/<key>/chunk-*/file-*.mp4`, several episodes per file) are not read or written
yet. Our metadata (seed, splits, tasks in order) rides in an extra episodes column,
`cbet_metadata` (JSON), which lerobot ignores.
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

from cbet_pipeline.data.foreign.base import ImportedEpisodes, exported_metadata, imported_episode
from cbet_pipeline.data.tables import column_to_numpy
from cbet_pipeline.files import new_stage, publish_directory
from cbet_pipeline.recording import RecordingError

FORMAT = "lerobot"
CODEBASE_VERSION = "v3.0"
INFO, STATS, TASKS, EPISODES_DIR = "meta/info.json", "meta/stats.json", "meta/tasks.parquet", "meta/episodes"
DATA_PATH = "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
VIDEO_PATH = "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4"
EPISODES_PATH = "meta/episodes/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet"
DEFAULT_FEATURES = {
    "timestamp": {"dtype": "float32", "shape": [1], "names": None},
    **{k: {"dtype": "int64", "shape": [1], "names": None} for k in ("frame_index", "episode_index", "index", "task_index")},
}
QUANTILES = (0.01, 0.10, 0.50, 0.90, 0.99)
TIMESTAMP_TOLERANCE_S = 1e-4  # lerobot's own tolerance when it seeks a frame
OUR_METADATA = "cbet_metadata"
V21_ADVICE = ("this is the older v2.x layout (one parquet per episode, meta/episodes.jsonl); convert it with lerobot "
              "first: python -m lerobot.datasets.v30.convert_dataset_v21_to_v30 --repo-id=<id> (lerobot 0.4 to 0.5.0; "
              "lerobot.scripts.convert_dataset_v21_to_v30 from 0.5.1)")  # fmt: skip


@dataclass(frozen=True)
class LeRobotConfig:
    state_key: str = "observation.state"  # the LeRobot features that are our state and action
    action_key: str = "action"
    env_id: str | None = None  # None: the dataset's robot_type
    camera_keys: dict[str, str] = field(default_factory=dict)  # camera -> "observation.images.<cam>" (not yet read)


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


def write_lerobot(steps: pa.Table, episodes: pa.Table, folder: str | Path, state_names: list[str] | None = None,
                  action_names: list[str] | None = None, robot_type: str | None = None) -> Path:  # fmt: skip
    """Our tables as a LeRobot v3.0 folder (states and actions; one data file, one episodes
    file), published whole: built in a hidden sibling, then renamed into place."""
    folder = Path(folder)
    state, action = column_to_numpy(steps, "state"), column_to_numpy(steps, "action")
    lengths = episodes.column("length").to_numpy().astype(np.int64)
    first = episodes.column("first_row").to_numpy().astype(np.int64)
    metas = exported_metadata(episodes)
    fps = float(metas[0]["fps"])
    if any(float(m["fps"]) != fps for m in metas):
        raise ValueError("LeRobot has one fps per dataset; these episodes have several")
    order = np.concatenate([np.arange(f, f + n) for f, n in zip(first, lengths)])  # rows, episode by episode
    state, action = state[order], action[order]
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
    episode_rows: dict[str, list] = {"episode_index": list(range(len(lengths))),
                                     "tasks": [[_task_of(m)] for m in metas], "length": lengths.tolist(),
                                     "data/chunk_index": [0] * len(lengths), "data/file_index": [0] * len(lengths),
                                     "dataset_from_index": (ends - lengths).tolist(), "dataset_to_index": ends.tolist()}
    for key, values in per_feature.items():
        stats = [_stats(values[e - n : e]) for e, n in zip(ends, lengths)]
        for stat in stats[0]:
            episode_rows[f"stats/{key}/{stat}"] = [s[stat] for s in stats]
    episode_rows["meta/episodes/chunk_index"] = [0] * len(lengths)
    episode_rows["meta/episodes/file_index"] = [0] * len(lengths)
    episode_rows[OUR_METADATA] = [json.dumps(m, sort_keys=True) for m in metas]
    features = {
        "observation.state": {"dtype": "float32", "shape": [state.shape[1]], "names": state_names},
        "action": {"dtype": "float32", "shape": [action.shape[1]], "names": action_names},
        **DEFAULT_FEATURES,
    }
    info = {"codebase_version": CODEBASE_VERSION, "robot_type": robot_type or metas[0].get("env_id"),
            "total_episodes": len(lengths), "total_frames": int(lengths.sum()), "total_tasks": len(tasks),
            "chunks_size": 1000, "data_files_size_in_mb": 100, "video_files_size_in_mb": 200, "fps": fps,
            "splits": {"train": f"0:{len(lengths)}"}, "data_path": DATA_PATH, "video_path": None,
            "features": features}  # fmt: skip
    stage = new_stage(folder)
    try:
        (stage / "meta").mkdir()
        pq.write_table(pa.table(columns), _make(stage / DATA_PATH.format(chunk_index=0, file_index=0)),
                       compression="snappy")  # fmt: skip
        pq.write_table(pa.table(episode_rows), _make(stage / EPISODES_PATH.format(chunk_index=0, file_index=0)),
                       compression="snappy")  # fmt: skip
        pd.DataFrame({"task_index": np.arange(len(tasks), dtype=np.int64)},
                     index=pd.Index(tasks, name="task")).to_parquet(stage / TASKS)  # fmt: skip
        (stage / INFO).write_text(json.dumps(info, indent=4))
        (stage / STATS).write_text(json.dumps({k: _stats(v) for k, v in per_feature.items()}, indent=4))
        publish_directory(stage, folder)
    except BaseException:
        shutil.rmtree(stage, ignore_errors=True)
        raise
    return folder


def _vectors(table: pa.Table, key: str, where: Path) -> np.ndarray:
    """A vector feature [rows, n], stored as a fixed-size list (lerobot's writer) or a list."""
    column = table.column(key).combine_chunks()
    if pa.types.is_fixed_size_list(column.type):
        return column_to_numpy(table, key)
    if pa.types.is_list(column.type) or pa.types.is_large_list(column.type):
        sizes = set(pc.list_value_length(column).to_pylist())
        if len(sizes) != 1:
            raise RecordingError(where, f"column {key!r} has rows of different lengths {sorted(sizes)[:5]}")
        return column.flatten().to_numpy(zero_copy_only=False).reshape(len(column), sizes.pop())
    raise RecordingError(where, f"column {key!r} is {column.type}, not a vector per frame")


def _make(path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    return path


def _read_info(folder: Path) -> dict:
    path = folder / INFO
    if not path.is_file():
        if (folder / "meta/episodes.jsonl").is_file():
            raise RecordingError(path, f"missing; {V21_ADVICE}")
        raise RecordingError(path, "missing: a LeRobot dataset folder has meta/info.json")
    try:
        info = json.loads(path.read_text())
    except (ValueError, UnicodeDecodeError) as err:
        raise RecordingError(path, f"not JSON ({err})") from err
    version = info.get("codebase_version") if isinstance(info, dict) else None
    if not isinstance(version, str):
        raise RecordingError(path, "has no codebase_version (LeRobot v3.x datasets say \"v3.0\")")
    if version.startswith("v2"):
        raise RecordingError(path, f"codebase_version {version!r}: {V21_ADVICE}")
    if not version.startswith("v3."):
        raise RecordingError(path, f"codebase_version {version!r} is not supported (this reader reads v3.x)")
    for key in ("fps", "features", "total_episodes", "total_frames"):
        if key not in info:
            raise RecordingError(path, f"has no {key!r}")
    return info


def _read_parquets(folder: Path, pattern: str, what: str) -> list[tuple[Path, pa.Table]]:
    files = sorted(folder.glob(pattern))
    if not files:
        raise RecordingError(folder / pattern, f"no {what} files")
    out = []
    for path in files:
        try:
            out.append((path, pq.read_table(path)))
        except (pa.ArrowException, OSError) as err:
            raise RecordingError(path, f"unreadable parquet ({err})") from err
    return out


def read_lerobot(folder: str | Path, config: LeRobotConfig = LeRobotConfig()) -> ImportedEpisodes:
    """Every episode of a LeRobot v3 folder (states and actions), validated; raises
    RecordingError naming the file and the problem."""
    folder = Path(folder)
    info = _read_info(folder)
    fps = float(info["fps"])
    for key in (config.state_key, config.action_key, *config.camera_keys.values()):
        if key not in info["features"]:
            raise RecordingError(folder / INFO, f"the mapping names feature {key!r}, which this dataset lacks; it "
                                                f"has {sorted(info['features'])}")  # fmt: skip
    if config.camera_keys:
        raise RecordingError(folder / INFO, "reading LeRobot videos is not supported yet; map no cameras")
    episode_tables = _read_parquets(folder, "meta/episodes/chunk-*/file-*.parquet", "episode index")
    index = pa.concat_tables([t for _, t in episode_tables], promote_options="permissive").to_pylist()
    index.sort(key=lambda e: e["episode_index"])
    data = {}
    for path, table in _read_parquets(folder, "data/chunk-*/file-*.parquet", "data"):
        missing = {config.state_key, config.action_key, "episode_index", "frame_index", "timestamp"} - set(table.column_names)
        if missing:
            raise RecordingError(path, f"has no column(s) {sorted(missing)}")
        data[path.relative_to(folder).as_posix()] = table
    if info["total_episodes"] != len(index) or info["total_frames"] != sum(t.num_rows for t in data.values()):
        raise RecordingError(folder / INFO, f"says {info['total_episodes']} episodes and {info['total_frames']} frames; "
                                            f"the files hold {len(index)} and "
                                            f"{sum(t.num_rows for t in data.values())}")  # fmt: skip
    episodes = []
    for row in index:
        e = int(row["episode_index"])
        key = info.get("data_path", DATA_PATH).format(chunk_index=int(row["data/chunk_index"]),
                                                      file_index=int(row["data/file_index"]))  # fmt: skip
        if key not in data:
            raise RecordingError(folder / key, f"missing: episode {e}'s rows live there (meta/episodes)")
        table = data[key]
        rows = table.filter(pc.equal(table.column("episode_index"), e))
        if rows.num_rows != int(row["length"]):
            raise RecordingError(folder / key, f"episode {e} has {rows.num_rows} rows; meta/episodes says "
                                               f"{row['length']}")  # fmt: skip
        if "dataset_to_index" in row and int(row["dataset_to_index"]) - int(row["dataset_from_index"]) != rows.num_rows:
            raise RecordingError(folder / key, f"episode {e}: dataset_from_index..dataset_to_index spans "
                                               f"{int(row['dataset_to_index']) - int(row['dataset_from_index'])} rows, "
                                               f"the file has {rows.num_rows}")  # fmt: skip
        frame_index = rows.column("frame_index").to_numpy()
        if not np.array_equal(frame_index, np.arange(len(frame_index))):
            raise RecordingError(folder / key, f"episode {e}: frame_index is not 0..{len(frame_index) - 1} in order")
        timestamp = rows.column("timestamp").to_numpy().astype(np.float64)
        late = np.abs(timestamp - frame_index / fps)
        if (late > TIMESTAMP_TOLERANCE_S).any():
            t = int(np.argmax(late))
            raise RecordingError(folder / key, f"episode {e}: frame {t} has timestamp {timestamp[t]:.6f} s, not "
                                               f"{t / fps:.6f} s at {fps:g} fps (frames must not be resampled)")
        saved = json.loads(row[OUR_METADATA]) if row.get(OUR_METADATA) else {}
        name = saved.get("episode_name", f"episode_{e:06d}")
        extra = {**(saved.get("extra") or {}), "lerobot_episode_index": e, "lerobot_tasks": list(row.get("tasks") or [])}
        episodes.append(imported_episode(
            folder / name, _vectors(rows, config.state_key, folder / key), _vectors(rows, config.action_key, folder / key),
            env_id=saved.get("env_id", config.env_id or str(info.get("robot_type") or "unknown")), fps=fps,
            seed=saved.get("seed"), source=saved.get("source", f"{FORMAT}:{folder.name}"), extra=extra,
            timestamp=timestamp, what=f"{key} episode {e}"))  # fmt: skip
    return ImportedEpisodes(folder, FORMAT, episodes)
