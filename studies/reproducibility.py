"""Two fresh runs of the main chain give the same bits: a check anyone can rerun.

    python -m studies.reproducibility --env tiny --out /tmp/repro

makes two fresh clones of the committed tree (`git archive HEAD`: no data, no MLflow store)
in `--out`, runs collect -> ingest -> bins -> train -> evaluate with `kedro run --env <env>`
in each, then compares every output: SHA-256 of each file of the policy folder, the
resumable checkpoint, the bins, the steps table, the goal sets and the rollouts; the
episodes table row by row without the recordings' creation times (wall-clock metadata of
each raw episode); the metrics JSON files with timing keys (per second, wall time) left out.
It prints one line per output and exits 1 if anything differs; under a JSON or torch file
that differs it says, value by value, what does (keys added or removed, values changed), so a
refactor that renames or adds a field shows exactly that.

    python -m studies.reproducibility --env tiny --against 42e46e1

compares the tree of `--ref` with that of another revision instead (a refactor that must
not change what the chain produces).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import torch

from cbet_pipeline.data.tables import read_play_tables

TABLES = "data/02_intermediate/blockpush"
STAGES = ("collect", "ingest", "bins", "train", "evaluate")
# Outputs whose bytes must repeat (folders: every file under them).
BIT_EXACT = (
    "data/06_models/blockpush/cbet",
    "data/06_models/blockpush/bins",
    "data/06_models/blockpush/checkpoints",
    "data/02_intermediate/blockpush/steps.parquet",
    "data/02_intermediate/blockpush/ingest_report.json",
    "data/08_reporting/blockpush/train_history.json",
    "data/08_reporting/blockpush/goal_set_heldout.json",
    "data/08_reporting/blockpush/goal_set_train.json",
    "data/08_reporting/blockpush/evaluation_rollouts.csv",
)
# Metrics files compared value by value, timing figures left out.
METRICS = (
    "data/08_reporting/blockpush/collect_metrics.json",
    "data/08_reporting/blockpush/ingest_metrics.json",
    "data/08_reporting/blockpush/train_metrics.json",
    "data/08_reporting/blockpush/evaluation_metrics.json",
)
TIMING_MARKERS = ("per_s", "wall_s")


def fresh_copy(project: Path, destination: Path, ref: str = "HEAD") -> Path:
    """The tree of `ref` as a fresh clone would have it (data folders hold only .gitkeep)."""
    if destination.exists():
        shutil.rmtree(destination)
    destination.mkdir(parents=True)
    archive = subprocess.run(["git", "archive", ref], cwd=project, check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(destination)], input=archive, check=True)
    return destination


def run_chain(copy: Path, env: str) -> None:
    """The stages one `kedro run` each, as DVC runs them; their output goes to `run.log`."""
    # the copy's own code, not the installed (editable) package's, or --against compares one tree with itself
    environ = {**os.environ, "KEDRO_DISABLE_TELEMETRY": "true", "PYTHONPATH": str(copy / "src")}
    with open(copy / "run.log", "w") as log:
        for stage in STAGES:
            subprocess.run(["kedro", "run", "--env", env, "--pipelines", stage], cwd=copy, env=environ,
                           check=True, stdout=log, stderr=subprocess.STDOUT)  # fmt: skip


def digests(root: Path, rel: str) -> dict[str, str]:
    """SHA-256 of the file `rel`, or of every file under the folder `rel`."""
    path = root / rel
    files = sorted(p for p in path.rglob("*") if p.is_file()) if path.is_dir() else [path]
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest() for p in files if p.exists()}


def flattened(value: Any, prefix: str = "") -> dict[str, Any]:
    """{"a.b.0": leaf} of nested dicts and lists (tensors are leaves)."""
    if isinstance(value, dict):
        items = value.items()
    elif isinstance(value, (list, tuple)):
        items = enumerate(value)
    else:
        return {prefix: value}
    out = {}
    for key, item in items:
        out.update(flattened(item, f"{prefix}.{key}" if prefix else str(key)))
    return out


def _equal(x: Any, y: Any) -> bool:
    if isinstance(x, torch.Tensor) or isinstance(y, torch.Tensor):
        return isinstance(x, torch.Tensor) and isinstance(y, torch.Tensor) and torch.equal(x, y)
    return x == y


def _load(path: Path) -> Any:
    if path.suffix == ".json":
        return json.loads(path.read_text())
    return torch.load(path, map_location="cpu", weights_only=True)


def value_differences(a: Path, b: Path, limit: int = 8) -> str | None:
    """What differs between two JSON or torch files, value by value; None for other files."""
    if a.suffix not in (".json", ".pt") or not (a.is_file() and b.is_file()):
        return None
    fa, fb = flattened(_load(a)), flattened(_load(b))
    added, removed = sorted(set(fa) - set(fb)), sorted(set(fb) - set(fa))
    changed = sorted(k for k in set(fa) & set(fb) if not _equal(fa[k], fb[k]))
    if not (added or removed or changed):
        return "equal in value (formatting differs)"
    parts = [f"{what} {keys[:limit]}{' ...' if len(keys) > limit else ''}"
             for what, keys in (("new", added), ("gone", removed), ("changed", changed)) if keys]  # fmt: skip
    return "; ".join(parts) + f" of {len(fb)} values"


def episodes_without_recording_times(root: Path) -> list[dict]:
    """The episodes table as rows, less each recording's wall-clock creation time."""
    rows = read_play_tables(root / TABLES).episodes.to_pylist()
    for row in rows:
        metadata = json.loads(row["metadata_json"])
        metadata.pop("created_unix", None)
        row["metadata_json"] = metadata
    return rows


def non_timing_metrics(path: Path) -> dict:
    if not path.is_file():
        return {}
    metrics = json.loads(path.read_text())
    return {k: v for k, v in metrics.items() if not any(m in k for m in TIMING_MARKERS)}


def compare(a: Path, b: Path) -> list[str]:
    """One line per compared output; lines that start with DIFFERS mark a failure."""
    lines = []
    for rel in BIT_EXACT:
        da, db = digests(a, rel), digests(b, rel)
        for name, digest in da.items():
            same = db.get(name) == digest
            lines.append(f"{'same   ' if same else 'DIFFERS'} {digest[:16]} {name}")
            if not same and (explained := value_differences(a / name, b / name)) is not None:
                lines.append(f"          {explained}")
        if not da:
            lines.append(f"DIFFERS (missing) {rel}")
    same = episodes_without_recording_times(a) == episodes_without_recording_times(b)
    lines.append(
        f"{'same   ' if same else 'DIFFERS'} {TABLES}/episodes.parquet rows, recording times left out"
    )
    for rel in METRICS:
        ma, mb = non_timing_metrics(a / rel), non_timing_metrics(b / rel)
        diff = sorted(k for k in set(ma) | set(mb) if ma.get(k) != mb.get(k))
        lines.append(f"{'same   ' if not diff and ma else 'DIFFERS'} {len(ma)} non-timing metrics {rel}"
                     + (f" (differ: {diff})" if diff else ""))  # fmt: skip
    return lines


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--env", default="tiny", help="Kedro configuration environment")
    parser.add_argument("--out", type=Path, default=Path("/tmp/cbet-reproducibility"))
    parser.add_argument("--project", type=Path, default=Path.cwd())
    parser.add_argument("--ref", default="HEAD", help="the git revision to clone")
    parser.add_argument("--against", default=None, help="the second run's revision (default: --ref again)")
    args = parser.parse_args(argv)
    refs = (args.ref, args.against or args.ref)
    copies = [
        fresh_copy(args.project, args.out / f"run{i}", ref) for i, ref in zip((1, 2), refs, strict=True)
    ]
    for copy in copies:
        print(f"running {' -> '.join(STAGES)} in {copy}", flush=True)
        run_chain(copy, args.env)
    lines = compare(*copies)
    print("\n".join(lines))
    return 1 if any(line.startswith("DIFFERS") for line in lines) else 0


if __name__ == "__main__":
    sys.exit(main())
