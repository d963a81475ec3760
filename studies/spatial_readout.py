"""How precisely do a camera encoder's *spatial* feature maps place the blocks, per ResNet stage?

    python -m studies.spatial_readout --root . --encoder data/06_models/blockpush/visual_encoder

On the play tables and recordings of the project at `--root`, for each camera of a saved
visual encoder and each stage (layer2 12x12, layer3 6x6, layer4 3x3 at 96 px, and the pooled
512-D embedding), two read-outs of the blocks' xy, fitted on training frames and measured on
held-out frames (the encode diagnostic's frames and metric):

- `ridge`: a ridge regression on the flattened map (the linear read-out of the issue);
- `keypoints`: a spatial-softmax keypoint head (1x1 conv to K keypoints, learnable
  temperature, expected x and y) followed by a linear layer, trained with Adam on the
  block-xy regression directly: the most the policy's keypoint head can get from that map;
- `autoencoder`: the same head pretrained without labels as a spatial autoencoder (its
  keypoints reconstruct a 4x-downsampled thumbnail of each frame), then a ridge read-out of
  its keypoints: what the policy's heads start from with `head_pretraining_steps`.

Prints one JSON line per (camera, stage, read-out); `--out` also writes them to a file.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import torch
import torch.nn as nn

from cbet_pipeline.data.frames import load_camera_frames
from cbet_pipeline.data.tables import column_to_numpy, read_play_tables
from cbet_pipeline.encoders.byol import feature_maps
from cbet_pipeline.encoders.diagnostic import (
    DiagnosticConfig,
    keypoint_readout_error,
    position_probe_error,
    sample_rows,
)
from cbet_pipeline.encoders.features import VisualEncoder
from cbet_pipeline.encoders.fit import split_row_mask
from cbet_pipeline.envs.registry import dataset_description
from cbet_pipeline.models.keypoints import SpatialSoftmax, pretrain_by_reconstruction
from cbet_pipeline.seeding import seed_everything
from studies.parameters import stage_parameters

STAGES = ("layer2", "layer3", "layer4", "pooled")

PROBE_DIMS = dataset_description("blockpush").probe_dims  # the blocks' xy


def camera_readouts(root: Path, encoder: VisualEncoder, camera: str, stages: tuple[str, ...], steps: int,
                    autoencoder_steps: int = 1000) -> list[dict]:  # fmt: skip
    params = stage_parameters(root, "encode")
    diagnostic = DiagnosticConfig(**params["diagnostic"])
    tables = read_play_tables(root / "data/02_intermediate/blockpush")
    raw = root / "data/01_raw/blockpush"
    validation = split_row_mask(tables.steps, tables.episodes, "validation")
    queries = sample_rows(validation, diagnostic.queries, diagnostic.seed)
    database = sample_rows(~validation, diagnostic.database, diagnostic.seed + 2)
    states = column_to_numpy(tables.steps, "state")
    backbone, precision = encoder.backbones[camera], encoder.byol_configs[camera].precision
    maps, thumbnails = {}, None
    for name, rows in (("queries", queries), ("database", database)):
        images = load_camera_frames(tables.steps.take(rows), raw, camera)
        maps[name] = feature_maps(
            backbone, images, [s for s in stages if s != "pooled"] + ["layer4"], precision=precision
        )
        maps[name]["pooled"] = maps[name]["layer4"].mean(axis=(2, 3))
        if name == "database":
            thumbnails = nn.functional.avg_pool2d(
                torch.as_tensor(images).permute(0, 3, 1, 2).float() / 255, 4
            )
    results = []
    for stage in stages:
        train, query = maps["database"][stage], maps["queries"][stage]
        t0 = time.perf_counter()
        ridge = position_probe_error(PROBE_DIMS, train.reshape(len(train), -1), states[database],
                                     query.reshape(len(query), -1), states[queries])  # fmt: skip
        results.append({"camera": camera, "stage": stage, "readout": "ridge", "shape": list(train.shape[1:]),
                        "block_xy_mae_mm": 1000 * ridge["probe_block_xy_mae_m"], "wall_s": time.perf_counter() - t0})  # fmt: skip
        print(json.dumps(results[-1]), flush=True)
        if stage == "pooled":
            continue
        t0 = time.perf_counter()
        error = keypoint_readout_error(
            PROBE_DIMS, train, states[database], query, states[queries], steps=steps
        )
        results.append({"camera": camera, "stage": stage, "readout": "keypoints", "shape": list(train.shape[1:]),
                        "block_xy_mae_mm": 1000 * error, "wall_s": time.perf_counter() - t0})  # fmt: skip
        print(json.dumps(results[-1]), flush=True)
        t0 = time.perf_counter()
        seed_everything(0, torch.get_num_threads())
        head = SpatialSoftmax(*train.shape[1:], keypoints=32)
        losses = pretrain_by_reconstruction(head, torch.as_tensor(train), thumbnails, autoencoder_steps,
                                            generator=torch.Generator().manual_seed(0))  # fmt: skip
        head.eval()
        with torch.no_grad():
            points = {n: torch.cat([head(torch.as_tensor(m[i : i + 2048])) for i in range(0, len(m), 2048)]).numpy()
                      for n, m in (("database", train), ("queries", query))}  # fmt: skip
        error = position_probe_error(
            PROBE_DIMS, points["database"], states[database], points["queries"], states[queries]
        )
        results.append({"camera": camera, "stage": stage, "readout": "autoencoder", "shape": list(train.shape[1:]),
                        "block_xy_mae_mm": 1000 * error["probe_block_xy_mae_m"], "reconstruction_loss": losses[-1],
                        "wall_s": time.perf_counter() - t0})  # fmt: skip
        print(json.dumps(results[-1]), flush=True)
    return results


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--root", type=Path, default=Path.cwd(), help="a project that has run the main job")
    parser.add_argument("--encoder", type=Path, required=True, help="a saved visual encoder folder")
    parser.add_argument("--cameras", nargs="+", default=None)
    parser.add_argument("--stages", nargs="+", choices=STAGES, default=list(STAGES))
    parser.add_argument("--steps", type=int, default=3000, help="training steps of the keypoint read-out")
    parser.add_argument(
        "--autoencoder-steps", type=int, default=1000, help="pretraining steps of the autoencoder read-out"
    )
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    torch.set_num_threads(args.threads)
    encoder = VisualEncoder.load(args.encoder)
    lines = []
    for camera in args.cameras or encoder.cameras:
        lines += [
            json.dumps(r)
            for r in camera_readouts(
                args.root, encoder, camera, tuple(args.stages), args.steps, args.autoencoder_steps
            )
        ]
    if args.out:
        args.out.write_text("\n".join(lines) + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
