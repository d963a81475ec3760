"""Resolve the steps table's video references back into camera frames.

A row's frame of camera `c` is frame `c_frame` (or, without that column, `frame_index`) of
the MP4 `c_video`, relative to the raw dataset root. Our recordings keep one MP4 per
episode, so `frame_index` is the frame; LeRobot v3 shares one MP4 between many episodes, so
its imports carry `c_frame`, the frame's number inside the file.
"""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pyarrow as pa

from cbet_pipeline.recording import VideoCursor, VideoError


def camera_columns(steps: pa.Table) -> list[str]:
    """Camera names that the steps table references (columns named `<camera>_video`)."""
    return [c[: -len("_video")] for c in steps.column_names if c.endswith("_video")]


def video_frame_numbers(steps: pa.Table, camera: str) -> np.ndarray:
    """Each row's frame number inside its video file of `camera`."""
    column = f"{camera}_frame" if f"{camera}_frame" in steps.column_names else "frame_index"
    return steps.column(column).to_numpy().astype(np.int64)


def iter_episode_frames(
    steps: pa.Table, raw_root: str | Path, camera: str
) -> Iterator[tuple[slice, np.ndarray]]:
    """(row slice, uint8 frames) per run of rows of one episode in one video, in row order.

    Each file is decoded forward once while its rows come in order, whether it holds one
    episode or many; only the frames the rows name are kept."""
    if f"{camera}_video" not in steps.column_names:
        raise KeyError(f"the steps table has no camera {camera!r} (it has {camera_columns(steps)}); "
                       "re-ingest with that camera")  # fmt: skip
    refs = steps.column(f"{camera}_video").to_pylist()
    episode = steps.column("episode_index").to_numpy()
    numbers = video_frame_numbers(steps, camera)
    starts = [0] + [r for r in range(1, len(refs)) if refs[r] != refs[r - 1] or episode[r] != episode[r - 1]]
    cursor: VideoCursor | None = None
    try:
        for start, stop in zip(starts, [*starts[1:], len(refs)]):
            path = Path(raw_root) / refs[start]
            if cursor is None or cursor.path != path:
                if cursor is not None:
                    cursor.close()
                if not path.is_file():
                    raise FileNotFoundError(
                        f"{path}: video of camera {camera!r} is missing (rows {start}..{stop - 1})"
                    )
                cursor = VideoCursor(path)
            try:
                yield slice(start, stop), cursor.frames(numbers[start:stop])
            except VideoError as err:
                raise ValueError(f"{err} (the steps table's rows {start}..{stop - 1})") from err
    finally:
        if cursor is not None:
            cursor.close()


def load_camera_frames(steps: pa.Table, raw_root: str | Path, camera: str) -> np.ndarray:
    """Frames of `camera` for every row of `steps`, uint8 [rows, H, W, 3], in row order (any
    order: the rows are decoded sorted by file and frame, then put back)."""
    if f"{camera}_video" not in steps.column_names:
        raise KeyError(f"steps table has no camera {camera!r}; it has {camera_columns(steps)}")
    refs = steps.column(f"{camera}_video").combine_chunks().dictionary_encode().indices.to_numpy()
    order = np.lexsort((video_frame_numbers(steps, camera), refs))
    parts = [frames for _, frames in iter_episode_frames(steps.take(order), raw_root, camera)]
    if not parts:
        return np.empty((0, 0, 0, 3), dtype=np.uint8)
    frames = np.concatenate(parts)
    out = np.empty_like(frames)
    out[order] = frames
    return out
