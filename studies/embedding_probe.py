"""What the encode stage's embeddings say about the recorded state: a ridge probe per state column.

    python -m studies.embedding_probe --dataset fork
    python -m studies.embedding_probe --dataset fork --columns heading lateral y
    python -m studies.embedding_probe --dataset fork --columns heading lateral \
        --where x 50 125 --where on_left 1 1       # the left branch's first S-curve only
    python -m studies.embedding_probe --dataset fork --columns speed --motion 1 3 9

A visual policy can only act on what its embeddings carry. This fits a ridge regression from
each camera's embedding of a frame to each named state column on the training drives, and
reports the held-out (validation drives) mean absolute error beside the error of predicting the
training mean, and R^2. `--motion LAG` probes the embedding beside its change over the last LAG
frames of the same drive instead (what a policy's window of frames could read motion from).
Nothing in the catalog changes; prints one JSON line per camera (and lag).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from cbet_pipeline.data import column_to_numpy
from cbet_pipeline.data.episodes import Episodes
from cbet_pipeline.data.tables import read_mapped_table, read_play_tables
from cbet_pipeline.envs.registry import dataset_description
from studies.parameters import DATASET


def ridge_probe(x_train: np.ndarray, y_train: np.ndarray, x_test: np.ndarray, y_test: np.ndarray,
                alpha: float = 1.0) -> dict[str, float]:  # fmt: skip
    """Held-out MAE, the mean predictor's MAE and R^2 of a ridge regression on standardised inputs."""
    mean, std = x_train.mean(0), x_train.std(0) + 1e-6
    a, b = (x_train - mean) / std, (x_test - mean) / std
    a1, b1 = np.hstack([a, np.ones((len(a), 1))]), np.hstack([b, np.ones((len(b), 1))])
    weights = np.linalg.solve(a1.T @ a1 + alpha * np.eye(a1.shape[1]), a1.T @ y_train)
    error = b1 @ weights - y_test
    baseline = y_test - y_train.mean()
    return {"mae": float(np.abs(error).mean()), "mean_predictor_mae": float(np.abs(baseline).mean()),
            "r2": float(1 - (error**2).sum() / (baseline**2).sum())}  # fmt: skip


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument(
        "--root", type=Path, default=Path.cwd(), help="a project that has run the encode stage"
    )
    parser.add_argument("--dataset", default=DATASET)
    parser.add_argument(
        "--columns", nargs="+", default=None, help="state columns (default: all of the dataset's)"
    )
    parser.add_argument("--alpha", type=float, default=1.0)
    parser.add_argument("--max-train", type=int, default=20000, help="training frames used (a random subset)")
    parser.add_argument("--where", nargs=3, action="append", default=[], metavar=("COLUMN", "LOW", "HIGH"),
                        help="only frames whose state COLUMN lies in [LOW, HIGH] (repeatable)")  # fmt: skip
    parser.add_argument(
        "--motion",
        type=int,
        nargs="+",
        default=[],
        metavar="LAG",
        help="probe [embedding, embedding - embedding LAG frames earlier] (frames LAG or more into a drive)",
    )
    args = parser.parse_args(argv)
    task = dataset_description(args.dataset)
    tables = read_play_tables(args.root / f"data/02_intermediate/{args.dataset}")
    features = read_mapped_table(args.root / f"data/04_feature/{args.dataset}/step_features.arrow")
    steps = tables.steps
    if features.num_rows != steps.num_rows:
        raise ValueError(
            f"{args.dataset}: step_features has {features.num_rows} rows, the steps table {steps.num_rows}"
        )
    state = column_to_numpy(steps, "state").astype(np.float64)
    names = list(task.state_names)
    columns = args.columns or names
    unknown = (set(columns) | {column for column, _, _ in args.where}) - set(names)
    if unknown:
        raise ValueError(f"unknown state columns {sorted(unknown)}; {args.dataset} has {names}")
    selected = np.ones(steps.num_rows, dtype=bool)
    for column, low, high in args.where:
        value = state[:, names.index(column)]
        selected &= (value >= float(low)) & (value <= float(high))
    frame_index = steps.column("frame_index").to_numpy()
    validation_drives = Episodes.of(tables.episodes).row_mask("validation", steps.num_rows)
    embeddings = {
        camera: column_to_numpy(features, f"{camera}_embedding").astype(np.float64) for camera in task.cameras
    }
    for lag in args.motion or [0]:
        rows = selected & (frame_index >= lag)  # the frame LAG earlier is of the same drive
        train_rows = np.flatnonzero(~validation_drives & rows)
        validation = validation_drives & rows
        train_rows = np.random.default_rng(0).permutation(train_rows)[: args.max_train]
        for camera, x in embeddings.items():
            if lag:
                x = np.hstack([x, x - np.roll(x, lag, axis=0)])
            result = {"dataset": args.dataset, "camera": camera, "where": args.where, **({"motion_lag": lag} if lag else {}),
                      "train_frames": int(len(train_rows)), "validation_frames": int(validation.sum())}  # fmt: skip
            for name in columns:
                y = state[:, names.index(name)]
                result[name] = ridge_probe(
                    x[train_rows], y[train_rows], x[validation], y[validation], args.alpha
                )
            print(json.dumps(result), flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
