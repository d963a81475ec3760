"""LeRobot v3.0 folders written the way lerobot 0.5's own writer writes them, for the tests to
read and to hold our export against. Read from its source (lerobot `datasets/utils.py`,
`lerobot_dataset.py`, `video_utils.py`, `compute_stats.py`, v0.4.0 to v0.5.1): one data file
and one episodes file in chunk-000, vectors as fixed-size lists, the default features last,
tasks indexed by name; each episode's video encoded on its own (libsvtav1, yuv420p, g 2,
crf 30) and appended to the camera's file by remuxing (ffmpeg's concat demuxer, no
re-encode), its from_timestamp the running sum of the episodes' durations before it.
"""

from __future__ import annotations

import json
from pathlib import Path

import av
import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq


def _encode_episode(path: Path, frames: np.ndarray, fps: float) -> float:
    """lerobot's encode_video_frames defaults; returns the file's duration as lerobot reads it
    (get_video_duration_in_s: the stream's duration in its time base)."""
    with av.open(str(path), "w") as out:
        stream = out.add_stream("libsvtav1", rate=int(fps), options={"g": "2", "crf": "30", "preset": "12"})
        stream.width, stream.height, stream.pix_fmt = frames.shape[2], frames.shape[1], "yuv420p"
        for frame in frames:
            for packet in stream.encode(av.VideoFrame.from_ndarray(frame, format="rgb24")):
                out.mux(packet)
        for packet in stream.encode():
            out.mux(packet)
    with av.open(str(path)) as done:
        stream = done.streams.video[0]
        return float(stream.duration * stream.time_base)


def _concatenate(paths: list[Path], output: Path) -> None:
    """lerobot's concatenate_video_files: the concat demuxer, packets copied."""
    listing = output.with_suffix(".txt")
    listing.write_text("ffconcat version 1.0\n" + "".join(f"file '{p}'\n" for p in paths))
    with av.open(str(listing), format="concat", options={"safe": "0"}) as source:
        with av.open(str(output), "w", options={"movflags": "faststart"}) as out:
            template = source.streams.video[0]
            stream = out.add_stream_from_template(template=template, opaque=True)
            stream.time_base = template.time_base
            for packet in source.demux(template):
                if packet.dts is None:
                    continue
                packet.stream = stream
                out.mux(packet)
    listing.unlink()


def write_lerobot_reference(folder: Path, states: list[np.ndarray], actions: list[np.ndarray], fps: float,
                            frames: dict[str, list[np.ndarray]] | None = None) -> None:  # fmt: skip
    """Episodes of `states` and `actions` (and each camera's `frames`, uint8 [T, H, W, 3] per
    episode, as `observation.images.<camera>`), laid out as lerobot writes them."""
    frames = frames or {}
    lengths = [len(s) for s in states]
    n, count = sum(lengths), len(lengths)
    frame_index = np.concatenate([np.arange(k) for k in lengths])
    data = pa.table({
        "observation.state": pa.FixedSizeListArray.from_arrays(pa.array(np.concatenate(states).ravel()),
                                                               states[0].shape[1]),
        "action": pa.FixedSizeListArray.from_arrays(pa.array(np.concatenate(actions).ravel()), actions[0].shape[1]),
        "timestamp": pa.array((frame_index / fps).astype(np.float32)),
        "frame_index": pa.array(frame_index.astype(np.int64)),
        "episode_index": pa.array(np.repeat(np.arange(count), lengths).astype(np.int64)),
        "index": pa.array(np.arange(n, dtype=np.int64)),
        "task_index": pa.array(np.zeros(n, np.int64)),
    })  # fmt: skip
    (folder / "data/chunk-000").mkdir(parents=True)
    (folder / "meta/episodes/chunk-000").mkdir(parents=True)
    pq.write_table(
        data, folder / "data/chunk-000/file-000.parquet", compression="snappy", use_dictionary=True
    )
    ends = np.cumsum(lengths)
    episodes: dict[str, list] = {
        "episode_index": list(range(count)), "tasks": [["play"]] * count, "length": lengths,
        "data/chunk_index": [0] * count, "data/file_index": [0] * count,
        "dataset_from_index": (ends - lengths).tolist(), "dataset_to_index": ends.tolist(),
    }  # fmt: skip
    vector = {"dtype": "float32", "names": None}
    features = {"observation.state": {**vector, "shape": [states[0].shape[1]]},
                "action": {**vector, "shape": [actions[0].shape[1]]}}  # fmt: skip
    for camera, per_episode in frames.items():
        key = f"observation.images.{camera}"
        folder_of = folder / f"videos/{key}/chunk-000"
        folder_of.mkdir(parents=True)
        parts, start = [], 0.0
        for e, episode_frames in enumerate(per_episode):
            part = folder / f"tmp_{camera}_{e:03d}.mp4"
            duration = _encode_episode(part, episode_frames, fps)
            episodes.setdefault(f"videos/{key}/chunk_index", []).append(0)
            episodes.setdefault(f"videos/{key}/file_index", []).append(0)
            episodes.setdefault(f"videos/{key}/from_timestamp", []).append(start)
            episodes.setdefault(f"videos/{key}/to_timestamp", []).append(start + duration)
            start += duration
            parts.append(part)
        _concatenate(parts, folder_of / "file-000.mp4")
        for part in parts:
            part.unlink()
        h, w = per_episode[0].shape[1:3]
        for stat in ("min", "max", "mean", "std"):
            episodes[f"stats/{key}/{stat}"] = [[[[0.5]]] * 3 for _ in range(count)]
        episodes[f"stats/{key}/count"] = [[len(f)] for f in per_episode]
        features[key] = {"dtype": "video", "shape": [h, w, 3], "names": ["height", "width", "channels"],
                         "info": {"video.height": h, "video.width": w, "video.codec": "av1", "video.pix_fmt": "yuv420p",
                                  "video.is_depth_map": False, "video.fps": int(fps), "video.channels": 3,
                                  "has_audio": False}}  # fmt: skip
    episodes["stats/action/mean"] = [a.mean(0).tolist() for a in actions]
    episodes["stats/action/count"] = [[k] for k in lengths]
    episodes["meta/episodes/chunk_index"] = [0] * count
    episodes["meta/episodes/file_index"] = [0] * count
    pq.write_table(pa.Table.from_pydict(episodes), folder / "meta/episodes/chunk-000/file-000.parquet")
    pd.DataFrame({"task_index": [0]}, index=pd.Index(["play"], name="task")).to_parquet(
        folder / "meta/tasks.parquet"
    )
    features.update({"timestamp": {"dtype": "float32", "shape": [1], "names": None},
                     **{k: {"dtype": "int64", "shape": [1], "names": None}
                        for k in ("frame_index", "episode_index", "index", "task_index")}})  # fmt: skip
    info = {"codebase_version": "v3.0", "robot_type": "franka", "total_episodes": count, "total_frames": n,
            "total_tasks": 1, "chunks_size": 1000, "data_files_size_in_mb": 100, "video_files_size_in_mb": 200,
            "fps": fps, "splits": {"train": f"0:{count}"},
            "data_path": "data/chunk-{chunk_index:03d}/file-{file_index:03d}.parquet",
            "video_path": "videos/{video_key}/chunk-{chunk_index:03d}/file-{file_index:03d}.mp4",
            "features": features}  # fmt: skip
    (folder / "meta/info.json").write_text(json.dumps(info, indent=4))
