"""How fast play data goes out to the field's formats and back in, and what the videos lose.

On an ingested dataset (the block-push main job's 500 episodes by default), for each format:
export (our tables -> the format on disk) and import (the format -> validated episodes -> our
tables, what the ingest stage does with an import source), in steps/s and, with cameras,
frames/s (steps x cameras). LeRobot is measured with lerobot's own AV1 encoding and with
lossless H.264; its frames are compared with the originals (PSNR, and exact equality for the
lossless one). BeT's relay-kitchen arrays are import only: the study writes the dataset's
states as BeT pads them. Our own ingest of the raw recordings is the reference.

    python -m studies.format_throughput --dataset blockpush

Run it alone: the timings mean nothing beside another busy process on 2 cores. It prints one
JSON line per measurement and appends them to `--out`.
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from cbet_pipeline.data.foreign import read_bet_arrays
from cbet_pipeline.data.foreign.lerobot import LeRobotConfig, LeRobotVideoConfig, read_lerobot, write_lerobot
from cbet_pipeline.data.foreign.minari import MinariConfig, read_minari, write_minari
from cbet_pipeline.data.frames import camera_columns, iter_episode_frames
from cbet_pipeline.data.ingest import IngestConfig, ingest_imported, ingest_recordings
from cbet_pipeline.data.tables import PlayTables, column_to_numpy, read_play_tables

LOSSLESS = LeRobotVideoConfig(codec="libx264rgb", crf=0, preset="ultrafast")


def write_bet_arrays(tables: PlayTables, folder: Path) -> Path:
    """The states and actions as BeT's relay-kitchen folder pads them: [episodes, T, D], zeros
    after each episode's end, and the existence mask."""
    state, action = column_to_numpy(tables.steps, "state"), column_to_numpy(tables.steps, "action")
    first, length = (
        tables.episodes.column("first_row").to_numpy(),
        tables.episodes.column("length").to_numpy(),
    )
    obs = np.zeros((len(length), length.max(), state.shape[1]), np.float32)
    act = np.zeros((len(length), length.max(), action.shape[1]), np.float32)
    mask = np.zeros((len(length), length.max()), np.float32)
    for i, (f, n) in enumerate(zip(first, length)):
        obs[i, :n], act[i, :n], mask[i, :n] = state[f : f + n], action[f : f + n], 1.0
    folder.mkdir(parents=True)
    for name, values in (("observations_seq", obs), ("actions_seq", act), ("existence_mask", mask)):
        np.save(folder / f"{name}.npy", values)
    return folder


def _timed(what: str, steps: int, cameras: int, run: Callable[[], object]) -> tuple[dict, object]:
    start = time.perf_counter()
    result = run()
    wall = time.perf_counter() - start
    row = {"what": what, "wall_s": round(wall, 2), "steps_per_s": round(steps / wall, 1)}
    if cameras:
        row["frames_per_s"] = round(steps * cameras / wall, 1)
    print(json.dumps(row), flush=True)
    return row, result


def _frame_agreement(ours: PlayTables, raw_root: Path, back, folder: Path, camera: str) -> dict:
    """PSNR (dB, over all frames) and the share of frames equal to the bit, episode by episode."""
    squared, pixels, equal, frames = 0.0, 0, 0, 0
    for (_, mine), (_, theirs) in zip(iter_episode_frames(ours.steps, raw_root, camera),
                                      iter_episode_frames(back.steps, folder, camera)):  # fmt: skip
        diff = mine.astype(np.float64) - theirs
        squared += float((diff**2).sum())
        pixels += diff.size
        equal += int((diff.reshape(len(diff), -1) == 0).all(1).sum())
        frames += len(diff)
    mse = squared / pixels
    return {"camera": camera, "psnr_db": round(10 * np.log10(255**2 / mse), 2) if mse else float("inf"),
            "frames_equal": equal / frames}  # fmt: skip


def run(dataset: str, tables_dir: Path, raw_root: Path, work: Path, skip_psnr: bool = False) -> list[dict]:
    ours = read_play_tables(tables_dir)
    steps = ours.steps.num_rows
    cameras = camera_columns(ours.steps)
    no_split = IngestConfig(validation_fraction=0.0, workers=1)
    rows: list[dict] = []

    def measure(what: str, count_cameras: int, fn: Callable[[], object]):
        row, result = _timed(what, steps, count_cameras, fn)
        rows.append({"dataset": dataset, "steps": steps, "episodes": ours.episodes.num_rows, **row})
        return result

    measure("ours: ingest of the raw recordings (videos decoded and checked)", len(cameras),
            lambda: ingest_recordings(raw_root, IngestConfig(validation_fraction=0.0)))  # fmt: skip

    bet = write_bet_arrays(ours, work / "bet")
    measure("bet: import", 0, lambda: ingest_imported(read_bet_arrays(bet), no_split))

    for data_format in ("hdf5", "arrow"):
        config = MinariConfig(
            dataset_id=f"cbet/{dataset}/{data_format}-v0", datasets_path=str(work / "minari")
        )
        measure(f"minari {data_format}: export", 0,
                lambda c=config, f=data_format: write_minari(ours.steps, ours.episodes, c, f))  # fmt: skip
        measure(
            f"minari {data_format}: import", 0, lambda c=config: ingest_imported(read_minari(c), no_split)
        )

    mapping = LeRobotConfig(camera_keys={c: f"observation.images.{c}" for c in cameras})
    for name, video in (
        ("lerobot av1 (lerobot's default)", LeRobotVideoConfig()),
        ("lerobot lossless h264", LOSSLESS),
    ):
        folder = work / name.split(" (")[0].replace(" ", "_")
        measure(f"{name}: export", len(cameras),
                lambda f=folder, v=video: write_lerobot(ours.steps, ours.episodes, f, raw_root=raw_root, video=v))  # fmt: skip
        back = measure(f"{name}: import (every video decoded and checked)", len(cameras),
                       lambda f=folder: ingest_imported(read_lerobot(f, mapping), no_split))  # fmt: skip
        size = sum(p.stat().st_size for p in (folder / "videos").rglob("*.mp4")) / 2**20
        rows.append({"dataset": dataset, "what": f"{name}: videos", "videos_mb": round(size, 1)})
        if not skip_psnr:
            for camera in cameras:
                rows.append({"dataset": dataset, "what": f"{name}: frames",
                             **_frame_agreement(ours, raw_root, back, folder, camera)})  # fmt: skip
                print(json.dumps(rows[-1]), flush=True)
    measure(
        "lerobot states only: export",
        0,
        lambda: write_lerobot(ours.steps, ours.episodes, work / "lerobot_states"),
    )
    measure(
        "lerobot states only: import",
        0,
        lambda: ingest_imported(read_lerobot(work / "lerobot_states"), no_split),
    )
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--dataset", default="blockpush")
    parser.add_argument(
        "--tables", type=Path, help="ingested tables (default data/02_intermediate/<dataset>)"
    )
    parser.add_argument("--raw", type=Path, help="the raw recordings (default data/01_raw/<dataset>)")
    parser.add_argument("--skip-psnr", action="store_true", help="do not compare the frames")
    parser.add_argument(
        "--out", type=Path, help="JSON lines (default data/08_reporting/<dataset>/format_throughput.jsonl)"
    )
    args = parser.parse_args(argv)
    tables = args.tables or Path(f"data/02_intermediate/{args.dataset}")
    raw = args.raw or Path(f"data/01_raw/{args.dataset}")
    out = args.out or Path(f"data/08_reporting/{args.dataset}/format_throughput.jsonl")
    work = Path(tempfile.mkdtemp(prefix="format_throughput_"))
    try:
        rows = run(args.dataset, tables, raw, work, args.skip_psnr)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    out.parent.mkdir(parents=True, exist_ok=True)
    with out.open("a") as f:
        for row in rows:
            f.write(json.dumps(row) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
