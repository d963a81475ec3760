"""How much does a C-BeT training step slow down beside a competing process, per thread setting?

Each setting runs `python -m benchmarks.bench train-step --beside-busy` in a fresh
process (libgomp reads its wait policy once, when torch loads it), which times the step alone
and then beside `--competitors` busy processes (`python -c "while True: pass"`, normal
priority) that the bench starts and stops itself:

- `spin`: libgomp's own default, threads spin 300,000 iterations before they sleep
  (`GOMP_SPINCOUNT=300000`), what the project did before;
- `short-spin`: the project's default now, 300 iterations (`GOMP_SPINCOUNT=300`, set by
  `cbet_pipeline` when the user set neither it nor `OMP_WAIT_POLICY`);
- `sleep`: no spinning at all (`OMP_WAIT_POLICY=PASSIVE`);
- `one-thread`: `num_threads: 1` (other bits than two threads: a different configuration).

    python -m studies.cpu_sharing --shapes blockpush kitchen-default --repeats 3

It prints a markdown table of medians over the repeats and appends one JSON line per run to
`--out` (default data/08_reporting/cpu_sharing.jsonl). Run it on an otherwise idle machine.

`--stage PROJECT` measures the stage instead of the bench: one epoch of the main job's
`kedro run --pipelines train` in PROJECT (a copy whose block-push ingest and bins have run,
e.g. the scaling study's `episodes_500`), alone and while `kedro run --env tiny --pipelines
ingest` runs over and over in a fresh tiny copy beside it, the competitor of the issue:

    python -m studies.cpu_sharing --stage /work/scaling/episodes_500 \
        --settings spin short-spin --repeats 2
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

from studies.reproducibility import fresh_copy
from studies.scaling import PROJECT, kedro_environment, run_stage, training_progress

SETTINGS = {  # name: (threads, environment changes)
    "spin": (2, {"GOMP_SPINCOUNT": "300000"}),
    "short-spin": (2, {"GOMP_SPINCOUNT": "300"}),
    "sleep": (2, {"OMP_WAIT_POLICY": "PASSIVE"}),
    "one-thread": (1, {"GOMP_SPINCOUNT": "300"}),
}


def _environment(setting: str) -> dict[str, str]:
    changes = SETTINGS[setting][1]
    return {k: v for k, v in os.environ.items() if k not in ("GOMP_SPINCOUNT", "OMP_WAIT_POLICY")} | changes


def run_bench(shape: str, setting: str, competitors: int, steps: int) -> dict[str, float]:
    """One bench process: samples/s alone and beside the competitors."""
    threads = SETTINGS[setting][0]
    env = _environment(setting)
    command = [sys.executable, "-m", "benchmarks.bench", "train-step", "--shape", shape, "--threads", str(threads),
               "--steps", str(steps), "--beside-busy", "--competitors", str(competitors)]  # fmt: skip
    output = subprocess.run(command, env=env, capture_output=True, text=True, check=True).stdout
    values = dict(line.split("=", 1) for line in output.splitlines() if "=" in line and " " not in line)
    return {"alone": float(values["samples_per_s"]), "beside": float(values["beside_busy_samples_per_s"])}


TINY_INGEST = ["kedro", "run", "--env", "tiny", "--pipelines", "ingest", "--namespaces", "blockpush"]


@contextmanager
def repeated_tiny_ingest(copy: Path, log, setting: str) -> Iterator[list[int]]:
    """`kedro run --env tiny --pipelines ingest` in `copy` under the same thread setting,
    started again as soon as it ends, for as long as the block runs (the issue's competitor);
    yields [runs finished so far]."""
    env = kedro_environment(_environment(setting))
    stop, finished = threading.Event(), [0]

    def loop() -> None:
        while not stop.is_set():
            proc = subprocess.Popen(TINY_INGEST, cwd=copy, env=env, stdout=log, stderr=subprocess.STDOUT)
            while proc.poll() is None:
                if stop.wait(0.1):
                    proc.terminate()
                    proc.wait()
                    return
            finished[0] += proc.returncode == 0

    thread = threading.Thread(target=loop, daemon=True)
    thread.start()
    try:
        yield finished
    finally:
        stop.set()
        thread.join()


def tiny_competitor_copy(workdir: Path) -> Path:
    """A fresh copy of the project with the tiny block-push recordings its ingest reads."""
    copy = fresh_copy(PROJECT, workdir / "tiny_competitor")
    subprocess.run(["kedro", "run", "--env", "tiny", "--pipelines", "collect", "--namespaces", "blockpush"], cwd=copy,
                   env=kedro_environment(), check=True, capture_output=True)  # fmt: skip
    return copy


def run_train_stage(project: Path, setting: str, competitor: Path | None, log_path: Path) -> dict:
    """One epoch of the main job's train stage in `project`: the epoch's samples/s and steps/s,
    alone or beside the repeated tiny ingest in `competitor`."""
    shutil.rmtree(project / "data/06_models/blockpush/checkpoints", ignore_errors=True)  # no resume
    threads = SETTINGS[setting][0]
    params = f"blockpush.train.optimization.epochs=1,blockpush.train.optimization.num_threads={threads}"
    args = ["--pipelines", "train", "--namespaces", "blockpush", "--params", params]
    with open(log_path, "w") as log:
        if competitor is None:
            wall = run_stage(project, args, log, env=_environment(setting))
            competitor_runs = None
        else:
            with repeated_tiny_ingest(competitor, log, setting) as finished:
                wall = run_stage(project, args, log, env=_environment(setting))
            competitor_runs = finished[0]
    metrics = json.loads((project / "data/08_reporting/blockpush/train_metrics.json").read_text())
    return {
        "wall_s": wall["wall_s"],
        "samples_per_s": round(metrics["samples_per_s"]),
        "steps_per_s": training_progress(log_path).get("steps_per_s"),
        "competitor_runs": competitor_runs,
    }


def stage_study(project: Path, settings: list[str], repeats: int, out: Path) -> None:
    """Alone and beside the tiny ingest, per setting, interleaved; prints the medians."""
    competitor = tiny_competitor_copy(project.parent)
    runs: dict[tuple[str, str], list[dict]] = {
        (st, b): [] for st in settings for b in ("alone", "beside tiny ingest")
    }
    for repeat in range(repeats):
        for setting, beside in runs:
            log_path = (
                project.parent
                / f"cpu_sharing_{setting}_{repeat}_{'alone' if beside == 'alone' else 'beside'}.log"
            )
            row = run_train_stage(project, setting, None if beside == "alone" else competitor, log_path)
            runs[setting, beside].append(row)
            record = {"stage": "train", "project": str(project), "setting": setting, "beside": beside,
                      "repeat": repeat, **row}  # fmt: skip
            print(json.dumps(record), flush=True)
            with out.open("a") as f:
                f.write(json.dumps(record) + "\n")
    print(f"\nmedians of {repeats} runs: one epoch of `kedro run --pipelines train` in {project}")
    print("| setting | alone steps/s | beside tiny ingest steps/s | slowdown | samples/s alone / beside |")
    print("|---|---|---|---|---|")
    for setting in settings:
        alone, beside = ({key: statistics.median(r[key] for r in runs[setting, b]) for key in ("steps_per_s", "samples_per_s")}
                         for b in ("alone", "beside tiny ingest"))  # fmt: skip
        print(
            f"| {setting} | {alone['steps_per_s']:.1f} | {beside['steps_per_s']:.1f} | "
            f"{alone['steps_per_s'] / beside['steps_per_s']:.2f}x | "
            f"{alone['samples_per_s']:,.0f} / {beside['samples_per_s']:,.0f} |"
        )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--shapes", nargs="+", default=["blockpush", "kitchen-default"])
    parser.add_argument("--settings", nargs="+", choices=sorted(SETTINGS), default=list(SETTINGS))
    parser.add_argument("--competitors", type=int, default=1)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--steps", type=int, default=200)
    parser.add_argument("--out", type=Path, default=Path("data/08_reporting/cpu_sharing.jsonl"))
    parser.add_argument(
        "--stage",
        type=Path,
        metavar="PROJECT",
        help="time the train stage in this project copy beside a repeated tiny ingest, not the bench",
    )
    args = parser.parse_args(argv)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    if args.stage is not None:
        stage_study(args.stage.resolve(), args.settings, args.repeats, args.out)
        return 0
    runs: dict[tuple[str, str], list[dict[str, float]]] = {
        (sh, st): [] for sh in args.shapes for st in args.settings
    }
    # settings interleaved, so a drift of the machine's speed hits them all
    for repeat in range(args.repeats):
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
