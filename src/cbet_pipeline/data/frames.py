"""Resolve the steps table's video references back into camera frames."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pyarrow as pa

from cbet_pipeline.recording import read_video


def camera_columns(steps: pa.Table) -> list[str]:
    """Camera names that the steps table references (columns named `<camera>_video`)."""
    return [c[: -len("_video")] for c in steps.column_names if c.endswith("_video")]


def load_camera_frames(steps: pa.Table, raw_root: str | Path, camera: str) -> np.ndarray:
    """Frames of `camera` for every row of `steps`, uint8 [rows, H, W, 3], in row order."""
    column = f"{camera}_video"
    if column not in steps.column_names:
        raise KeyError(f"steps table has no camera {camera!r}; it has {camera_columns(steps)}")
    refs = steps.column(column).to_pylist()
    frame_index = steps.column("frame_index").to_numpy()
    out: np.ndarray | None = None
    cache: dict[str, np.ndarray] = {}
    for row, (ref, idx) in enumerate(zip(refs, frame_index)):
        if ref not in cache:
            cache.clear()  # rows come grouped by episode: keep one video decoded at a time
            cache[ref] = read_video(Path(raw_root) / ref)
        frame = cache[ref][idx]
        if out is None:
            out = np.empty((len(refs), *frame.shape), dtype=np.uint8)
        out[row] = frame
    return out if out is not None else np.empty((0, 0, 0, 3), dtype=np.uint8)
