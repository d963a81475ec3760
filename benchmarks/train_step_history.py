"""The training step's speed across the project's history: each revision's own `train-step`
bench, run from a `git archive` of it, the revisions alternating round by round so that the
machine's drift falls on all of them alike.

    python -m benchmarks.train_step_history c555c02 b689011 HEAD --threads 2 --rounds 3

prints samples/s per revision and round, and each revision's median. A revision before the
benchmarks moved out of the package runs `python -m cbet_pipeline.bench`, a later one
`python -m benchmarks.bench`; both time the same step (batch gathering, forward, backward,
clip, AdamW) on random play of the block-push shape. GOMP_SPINCOUNT is the project's own
(300) unless `--spin-count` says otherwise, for revisions from before the project set it too.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path


def archive(project: Path, revision: str, destination: Path) -> Path:
    """The tree of `revision` in `destination` (no data, no git)."""
    destination.mkdir(parents=True)
    tree = subprocess.run(["git", "archive", revision], cwd=project, check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(destination)], input=tree, check=True)
    return destination


def bench_command(tree: Path, shape: str, threads: int, steps: int) -> list[str]:
    module = "benchmarks.bench" if (tree / "benchmarks/bench.py").is_file() else "cbet_pipeline.bench"
    return [sys.executable, "-m", module, "train-step", "--shape", shape, "--threads", str(threads),
            "--steps", str(steps)]  # fmt: skip


def samples_per_s(tree: Path, command: list[str], spin_count: str) -> float:
    environ = {**os.environ, "PYTHONPATH": str(tree / "src"), "GOMP_SPINCOUNT": spin_count}
    out = subprocess.run(command, cwd=tree, env=environ, check=True, capture_output=True, text=True).stdout
    found = re.search(r"^samples_per_s=([\d.]+)", out, re.M)
    if found is None:
        raise RuntimeError(f"{tree}: no samples_per_s in the bench's output:\n{out[-2000:]}")
    return float(found.group(1))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("revisions", nargs="+")
    parser.add_argument("--project", type=Path, default=Path.cwd())
    parser.add_argument("--shape", default="blockpush")
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--steps", type=int, default=500)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--spin-count", default="300")
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="train-step-history-") as scratch:
        trees = {
            rev: archive(args.project, rev, Path(scratch) / f"{i}") for i, rev in enumerate(args.revisions)
        }
        results: dict[str, list[float]] = {rev: [] for rev in args.revisions}
        for round_ in range(1, args.rounds + 1):
            for rev, tree in trees.items():
                value = samples_per_s(
                    tree, bench_command(tree, args.shape, args.threads, args.steps), args.spin_count
                )
                results[rev].append(value)
                print(f"round {round_} {rev}: {value:.0f} samples/s", flush=True)
    print(f"shape={args.shape} threads={args.threads} steps={args.steps} GOMP_SPINCOUNT={args.spin_count}")
    for rev, values in results.items():
        print(
            f"{rev}: median {statistics.median(values):.0f} samples/s ({', '.join(f'{v:.0f}' for v in values)})"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
