"""The main job's convergence curve: held-out goal score against the training schedule.

    python -m studies.training_schedule --root . --epochs 15 25 40 --threads 1
    python -m studies.training_schedule --root . --epochs 20 --batch-size 128 --lr 0.0014
    python -m studies.training_schedule --root . --epochs 20 35 --lr 0.002 --seeds 0 1 2

A point of one training seed says little where the curve is steep (20 epochs at 2e-3 held out
0.935 on one machine and 0.695 on another from the same data and code: floating-point kernels
differ between CPUs); `--seeds` trains each schedule once per seed.

Each schedule runs as a user would run it: in a fresh copy of the committed tree (`git archive
HEAD`) holding the root's play data and action bins (hard links, so the copy costs no disk),
`kedro run --pipelines train,evaluate` with the schedule's parameters, one schedule at a time
on an otherwise idle machine. The cosine schedule's length is the run's length, so every point
is a training of its own, not a checkpoint of a longer one. One JSON line per schedule (the
evaluate stage's scores, the training's seconds and samples/s, the policy's SHA-256) is printed
and written to `--out`, then a markdown table.
"""

from __future__ import annotations

import argparse
import hashlib
import itertools
import json
import os
import shutil
import subprocess
import tempfile
import time
from pathlib import Path

import pandas as pd

from cbet_pipeline.evaluation.run import markdown_table
from studies.parameters import DATASET
from studies.records import RecordLines
from studies.reproducibility import fresh_copy
from studies.scaling import kedro_environment

# What train and evaluate read that the stages before them wrote.
INPUTS = ("data/01_raw/{d}", "data/02_intermediate/{d}", "data/06_models/{d}/bins")
SCORES = ("heldout_goal_score", "train_goal_score", "unconditional_goal_score")


def link_tree(source: Path, destination: Path) -> None:
    """`source` under `destination` as hard links (copies where the file system refuses links)."""
    shutil.copytree(source, destination, copy_function=_link_or_copy, dirs_exist_ok=True)


def _link_or_copy(src: str, dst: str) -> None:
    try:
        os.link(src, dst)
    except OSError:
        shutil.copy2(src, dst)


def folder_digest(folder: Path) -> str:
    """SHA-256 over the names and bytes of every file under `folder`."""
    digest = hashlib.sha256()
    for path in sorted(p for p in folder.rglob("*") if p.is_file()):
        digest.update(str(path.relative_to(folder)).encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def schedule_params(dataset: str, epochs: int, threads: int | None, batch_size: int | None, lr: float | None,
                    warmup_steps: int | None, seed: int | None = None) -> str:  # fmt: skip
    """The `--params` of one schedule: only what the study changes, the rest from conf/base."""
    prefix = f"{dataset}.train.optimization."
    chosen = {
        "epochs": epochs,
        "seed": seed,
        "num_threads": threads,
        "batch_size": batch_size,
        "lr": lr,
        "warmup_steps": warmup_steps,
    }
    return ",".join(f"{prefix}{key}={value}" for key, value in chosen.items() if value is not None)


def input_folders(
    root: Path, dataset: str, patterns: tuple[str, ...] = INPUTS, made_by: str = "bins"
) -> list[str]:
    """The folders of `root` (`patterns` of `{d}`, the dataset) that the study's stages read,
    checked before any copy is made; `made_by` names the stage that writes the last of them."""
    folders = [pattern.format(d=dataset) for pattern in patterns]
    for rel in folders:
        if not (root / rel).exists():
            raise FileNotFoundError(
                f"{root / rel} is missing: run `dvc repro {made_by}@{dataset}` in {root} first"
            )
    return folders


def run_in_copy(root: Path, copy: Path, folders: list[str], command: list[str], log) -> float:
    """`command` in `copy`, made fresh from `root`'s committed tree with `folders` linked in:
    its wall seconds."""
    fresh_copy(root, copy)
    for rel in folders:
        link_tree(root / rel, copy / rel)
    log.write(f"$ {' '.join(command)}\n")
    log.flush()
    # nothing sampled beside it (scaling.run_stage's memory poller takes a core's quarter)
    t0 = time.perf_counter()
    subprocess.run(
        command, cwd=copy, env=kedro_environment(), stdout=log, stderr=subprocess.STDOUT, check=True
    )
    return time.perf_counter() - t0


def run_schedule(root: Path, copy: Path, dataset: str, params: str, log) -> dict:
    """Train and evaluate once in `copy` (made fresh from `root`); the row of its figures."""
    command = ["kedro", "run", "--pipelines", "train,evaluate", "--namespaces", dataset, "--params", params]
    wall_s = run_in_copy(root, copy, input_folders(root, dataset), command, log)
    reporting = copy / "data/08_reporting" / dataset
    train = json.loads((reporting / "train_metrics.json").read_text())
    history = json.loads((reporting / "train_history.json").read_text())
    scores = json.loads((reporting / "evaluation_metrics.json").read_text())
    best = min(history, key=lambda epoch: epoch["validation_class_loss"])
    return {
        "params": params,
        **{key: scores.get(key) for key in SCORES},
        "epochs": len(history),
        "train_samples": round(train["samples_per_s"] * train["wall_s"]),
        "train_wall_s": round(train["wall_s"], 1),
        "train_samples_per_s": round(train["samples_per_s"]),
        "final_validation_class_loss": round(history[-1]["validation_class_loss"], 4),
        "lowest_validation_class_loss": round(best["validation_class_loss"], 4),
        "lowest_at_epoch": best["epoch"],
        "train_and_evaluate_wall_s": round(wall_s, 1),
        "policy_sha256": folder_digest(copy / "data/06_models" / dataset / "cbet"),
    }


def markdown(rows: list[dict]) -> str:
    columns = [*SCORES, "train_samples", "train_wall_s", "train_samples_per_s", "final_validation_class_loss"]
    return markdown_table(pd.DataFrame(rows).set_index("params")[columns])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--root", type=Path, default=Path.cwd(), help="a project that has run bins@<dataset>")
    parser.add_argument("--dataset", default=DATASET)
    parser.add_argument("--epochs", type=int, nargs="+", required=True)
    parser.add_argument(
        "--threads", type=int, default=None, help="train.optimization.num_threads (default: conf/base)"
    )
    parser.add_argument("--batch-size", type=int, default=None)
    parser.add_argument("--lr", type=float, default=None)
    parser.add_argument("--warmup-steps", type=int, default=None)
    parser.add_argument(
        "--seeds", type=int, nargs="+", default=[None], help="train.optimization.seed, one training each"
    )
    parser.add_argument(
        "--workdir", type=Path, default=None, help="where the copies go (default: a temporary folder)"
    )
    parser.add_argument(
        "--keep", action="store_true", help="keep each copy (<workdir>/epochs-<n>[-seed-<s>])"
    )
    parser.add_argument("--out", type=Path, default=None, help="also write the JSON lines here")
    args = parser.parse_args(argv)
    root = args.root.resolve()
    workdir = args.workdir or Path(tempfile.mkdtemp(prefix="training-schedule-"))
    workdir.mkdir(parents=True, exist_ok=True)
    input_folders(root, args.dataset)  # a missing input fails before the first copy, not after a training
    lines, rows = RecordLines(), []
    with open(workdir / "training_schedule.log", "a") as log:
        for epochs, seed in itertools.product(args.epochs, args.seeds):
            copy = workdir / (f"epochs-{epochs}" if seed is None else f"epochs-{epochs}-seed-{seed}")
            params = schedule_params(
                args.dataset, epochs, args.threads, args.batch_size, args.lr, args.warmup_steps, seed
            )
            rows.append(run_schedule(root, copy, args.dataset, params, log))
            lines.add(rows[-1])
            if not args.keep:
                shutil.rmtree(copy)
    lines.write(args.out)
    print(markdown(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
