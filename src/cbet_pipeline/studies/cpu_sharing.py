"""How much does a C-BeT training step slow down beside a competing process, per thread setting?

Each setting runs `python -m cbet_pipeline.bench train-step --beside-busy` in a fresh
process (libgomp reads its wait policy once, when torch loads it), which times the step alone
and then beside `--competitors` busy processes (`python -c "while True: pass"`, normal
priority) that the bench starts and stops itself:

- `spin`: libgomp's own default, threads spin 300,000 iterations before they sleep
  (`GOMP_SPINCOUNT=300000`), what the project did before;
- `short-spin`: the project's default now, 300 iterations (`GOMP_SPINCOUNT=300`, set by
  `cbet_pipeline` when the user set neither it nor `OMP_WAIT_POLICY`);
- `sleep`: no spinning at all (`OMP_WAIT_POLICY=PASSIVE`);
- `one-thread`: `num_threads: 1` (other bits than two threads: a different configuration).

    python -m cbet_pipeline.studies.cpu_sharing --shapes blockpush kitchen-default --repeats 3

It prints a markdown table of medians over the repeats and appends one JSON line per run to
`--out` (default data/08_reporting/cpu_sharing.jsonl). Run it on an otherwise idle machine.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

SETTINGS = {  # name: (threads, environment changes)
    "spin": (2, {"GOMP_SPINCOUNT": "300000"}),
    "short-spin": (2, {"GOMP_SPINCOUNT": "300"}),
    "sleep": (2, {"OMP_WAIT_POLICY": "PASSIVE"}),
    "one-thread": (1, {"GOMP_SPINCOUNT": "300"}),
}


def run_bench(shape: str, setting: str, competitors: int, steps: int) -> dict[str, float]:
    """One bench process: samples/s alone and beside the competitors."""
    threads, changes = SETTINGS[setting]
    env = {k: v for k, v in os.environ.items() if k not in ("GOMP_SPINCOUNT", "OMP_WAIT_POLICY")} | changes
    command = [sys.executable, "-m", "cbet_pipeline.bench", "train-step", "--shape", shape, "--threads", str(threads),
               "--steps", str(steps), "--beside-busy", "--competitors", str(competitors)]  # fmt: skip
    output = subprocess.run(command, env=env, capture_output=True, text=True, check=True).stdout
    values = dict(line.split("=", 1) for line in output.splitlines() if "=" in line and " " not in line)
    return {"alone": float(values["samples_per_s"]), "beside": float(values["beside_busy_samples_per_s"])}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--shapes", nargs="+", default=["blockpush", "kitchen-default"])
    parser.add_argument("--settings", nargs="+", choices=sorted(SETTINGS), default=list(SETTINGS))
    parser.add_argument("--competitors", type=int, default=1)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--out", type=Path, default=Path("data/08_reporting/cpu_sharing.jsonl"))
    args = parser.parse_args(argv)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    runs: dict[tuple[str, str], list[dict[str, float]]] = {(sh, st): [] for sh in args.shapes for st in args.settings}
    for repeat in range(args.repeats):  # settings interleaved, so a drift of the machine's speed hits them all
        for shape, setting in runs:
            runs[shape, setting].append(run_bench(shape, setting, args.competitors, args.steps))
            record = {"shape": shape, "setting": setting, "competitors": args.competitors, "repeat": repeat,
                      **runs[shape, setting][-1]}  # fmt: skip
            print(json.dumps(record), flush=True)
            with args.out.open("a") as f:
                f.write(json.dumps(record) + "\n")
    rows = []
    for (shape, setting), done in runs.items():
        alone = statistics.median(r["alone"] for r in done)
        beside = statistics.median(r["beside"] for r in done)
        slowdown = statistics.median(r["alone"] / r["beside"] for r in done)
        rows.append(f"| {shape} | {setting} | {alone:,.0f} | {beside:,.0f} | {slowdown:.2f}x |")
    print(f"\nmedians of {args.repeats} runs, beside {args.competitors} busy process(es)")
    print("| shape | setting | alone samples/s | beside busy samples/s | slowdown |\n|---|---|---|---|---|")
    print("\n".join(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
