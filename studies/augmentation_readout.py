"""How precisely do a camera's embeddings place the blocks, per BYOL augmentation preset?

    python -m studies.augmentation_readout --root . --camera overhead \
        --presets none byol shift --steps 300

On the play tables and recordings of the project at `--root` (run the main job first), for
each preset: a ResNet-18 from the same seeded initial weights, fine-tuned with BYOL for
`--steps` steps on the training split's frames (`none`: not fine-tuned), then a ridge
read-out of the blocks' xy fitted on training frames and measured on held-out frames: the
same frames, read-out and metric (`probe_block_xy_mae_m`) as the encode stage's diagnostic.
The other BYOL settings come from conf/base/parameters_encode.yml. Prints one JSON line per
preset; `--out` also writes them to a file.
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path

from cbet_pipeline.data.frames import load_camera_frames
from cbet_pipeline.data.tables import column_to_numpy, read_play_tables
from cbet_pipeline.encoders.byol import (
    BYOL,
    BYOLConfig,
    BYOLTrainConfig,
    embed_frames,
    resnet18_backbone,
    train_byol,
)
from cbet_pipeline.encoders.diagnostic import DiagnosticConfig, position_probe_error, sample_rows
from cbet_pipeline.encoders.fit import split_row_mask, training_frames
from cbet_pipeline.envs.registry import dataset_description
from cbet_pipeline.seeding import seed_everything
from studies.parameters import stage_parameters
from studies.records import RecordLines

PRESETS = ("none", "byol", "shift")

PROBE_DIMS = dataset_description("blockpush").probe_dims  # the blocks' xy


def readout_error(root: Path, camera: str, preset: str, steps: int, max_frames: int, threads: int) -> dict:
    """Fine-tune (unless `preset` is none) and measure the held-out read-out error."""
    params = stage_parameters(root, "encode")
    tables = read_play_tables(root / "data/02_intermediate/blockpush")
    raw = root / "data/01_raw/blockpush"
    diagnostic = DiagnosticConfig(**params["diagnostic"])
    training = BYOLTrainConfig(**{**params["training"], "steps": steps, "num_threads": threads})
    frames = training_frames(tables.steps, tables.episodes, raw, camera, max_frames, training.seed)
    config = BYOLConfig.from_dict({**params["byol"], "image_size": int(frames.shape[1]),
                                   "augmentation": "byol" if preset == "none" else preset})  # fmt: skip
    seed_everything(training.seed, threads)
    model = BYOL(config, resnet18_backbone())
    t0 = time.perf_counter()
    if preset != "none":
        train_byol(model, frames, training, desc=f"byol {preset}")
    byol_s = time.perf_counter() - t0

    validation = split_row_mask(tables.steps, tables.episodes, "validation")
    queries = sample_rows(validation, diagnostic.queries, diagnostic.seed)
    database = sample_rows(~validation, diagnostic.database, diagnostic.seed + 2)
    states = column_to_numpy(tables.steps, "state")
    embedded = {}
    for name, rows in (("queries", queries), ("database", database)):
        images = load_camera_frames(tables.steps.take(rows), raw, camera)
        embedded[name] = embed_frames(model.online_backbone, images, precision=config.precision, desc=name)
    error = position_probe_error(
        PROBE_DIMS, embedded["database"], states[database], embedded["queries"], states[queries]
    )
    return {
        "camera": camera, "preset": preset, "byol_steps": steps if preset != "none" else 0,
        "readout_block_xy_mae_mm": 1000 * error["probe_block_xy_mae_m"],
        "mean_predictor_mae_mm": 1000 * error["baseline_block_xy_mae_m"],
        "held_out_frames": len(queries), "training_frames": len(database), "byol_wall_s": byol_s,
        "augmentation": dataclasses.asdict(config)["augmentation"],
    }  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--root", type=Path, default=Path.cwd(), help="a project that has run the main job")
    parser.add_argument("--camera", default="overhead")
    parser.add_argument("--presets", nargs="+", choices=PRESETS, default=list(PRESETS))
    parser.add_argument("--steps", type=int, default=300, help="BYOL steps per preset")
    parser.add_argument("--max-frames", type=int, default=20000)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--out", type=Path, default=None, help="also write the JSON lines here")
    args = parser.parse_args(argv)
    lines = RecordLines()
    for preset in args.presets:
        lines.add(readout_error(args.root, args.camera, preset, args.steps, args.max_frames, args.threads))
    lines.write(args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
