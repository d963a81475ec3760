"""How the main job's cost grows with the play data: 1x, 4x and 10x the default block push
(500, 2000, 5000 episodes), and `train_visual` on 10x under a memory cap.

    python -m studies.scaling --episodes 500 2000 5000 --visual-cap-gib 2.5 \
        --keypoints-cap-gib 3.5 --stop-after-s 360

For each size, a fresh copy of the project (`git archive HEAD`) runs, as DVC would, one
`kedro run` per stage: collect, ingest, bins, then one training epoch. Each stage's wall
time and the peak resident memory of its whole process tree (PSS, the collect workers
included, sampled every 0.1 s) are measured, one stage at a time on an otherwise idle machine.

The visual part (`--visual-cap-gib`) gives the largest copy the encode stage's outputs
without rendering or embedding 1.1 M frames (ResNet-18 embeds about 140 frames/s on two
cores: over two hours for 10x): camera encoders with fresh ResNet-18 weights, and the
features table and layer4 feature maps with the shapes, dtypes and layout `encode` writes,
each a fixed random projection of the step's state. It then runs `kedro run --pipelines
train_visual` for one epoch, on the pooled embeddings and (`--env keypoints`) on the maps,
each inside a Linux memory cgroup whose limit lies well below the maps' size.
Rows go to `data/08_reporting/scaling.jsonl`; the table is printed.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import psutil
import pyarrow as pa

from cbet_pipeline.data.tables import column_to_numpy, fixed_size_list, read_play_tables, write_mapped_table
from cbet_pipeline.encoders.byol import EMBEDDING_DIM, BYOLConfig, resnet18_backbone
from cbet_pipeline.encoders.features import (
    MAP_DTYPE,
    FeatureMaps,
    VisualEncoder,
    VisualObservationConfig,
    embedding_column,
    proprio_features,
)
from cbet_pipeline.metrics import markdown_rows
from studies.reproducibility import fresh_copy

DATASET = "blockpush"
PROJECT = Path(__file__).resolve().parents[1]
MAP_SHAPE = (512, 3, 3)  # ResNet-18 layer4 at 96 px
# The memory poller sleeps this many times as long as a poll took: reading every process's
# smaps of a big process tree every 0.1 s took about a quarter of a core, which the timed stage lost.
POLL_IDLE_RATIO = 19  # at most 5% of a core
CGROUP_ROOT = Path("/sys/fs/cgroup/memory")  # cgroup v1; v2 has memory.max under /sys/fs/cgroup


def tree_pss(process: psutil.Process) -> int:
    """Proportional set size (resident bytes, pages shared between processes split among
    them) of a process and all its descendants: summing RSS would count the libraries the
    collect workers share once per worker."""
    total = 0
    for p in [process, *process.children(recursive=True)]:
        try:
            total += p.memory_full_info().pss
        except psutil.Error:
            pass
    return total


PROGRESS = re.compile(r"train:\s+\d+%\|[^|]*\|\s*(\d+)/(\d+) \[([\d:]+)<")


def training_progress(log_path: Path) -> dict:
    """Steps done, steps in the epoch and steps/s, from the last training progress bar in the log."""
    found = PROGRESS.findall(log_path.read_text(errors="replace"))
    if not found:
        return {}
    done, total, elapsed = found[-1]
    seconds = sum(int(x) * 60**i for i, x in enumerate(reversed(elapsed.split(":"))))
    return {"steps_done": int(done), "steps_in_epoch": int(total),
            "steps_per_s": round(int(done) / seconds, 2) if seconds else None}  # fmt: skip


def kedro_environment(base: dict[str, str] | None = None) -> dict[str, str]:
    """`base` (default this process's environment) as a study's `kedro run` needs it: no
    telemetry, headless MuJoCo rendering unless the user chose a backend."""
    base = dict(os.environ if base is None else base)
    return {**base, "KEDRO_DISABLE_TELEMETRY": "true", "MUJOCO_GL": base.get("MUJOCO_GL", "egl")}


def run_stage(copy: Path, args: list[str], log, cgroup: Path | None = None, stop_after_s: float | None = None,
              env: dict[str, str] | None = None) -> dict:  # fmt: skip
    """One `kedro run` (in `env`, default this process's): wall seconds and the peak memory of
    its process tree (PSS; inside a cgroup, the group's anonymous memory)."""
    env = kedro_environment(env)
    command = ["kedro", "run", *args]
    log.write(f"$ {' '.join(command)}\n")
    log.flush()

    def enter_cgroup():
        if cgroup is not None:
            (cgroup / "cgroup.procs").write_text(str(os.getpid()))

    t0 = time.perf_counter()
    proc = subprocess.Popen(
        command, cwd=copy, env=env, stdout=log, stderr=subprocess.STDOUT, preexec_fn=enter_cgroup
    )
    watched, peak, stopped = psutil.Process(proc.pid), 0, False
    while proc.poll() is None:
        if stop_after_s is not None and time.perf_counter() - t0 > stop_after_s:
            proc.terminate()  # Kedro ends its MLflow run on SIGTERM
            proc.wait()
            stopped = True
            break
        # in a cgroup, PSS would count mapped pages another cgroup's page cache holds; the group's own count does not
        polled = time.perf_counter()
        peak = max(peak, tree_pss(watched) if cgroup is None else cgroup_stat(cgroup)["total_rss"])
        time.sleep(max(0.1, POLL_IDLE_RATIO * (time.perf_counter() - polled)))
    wall = time.perf_counter() - t0
    if not stopped and proc.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} failed ({proc.returncode}); see {copy / 'scaling.log'}")
    return {
        "wall_s": round(wall, 1),
        **({"stopped_after_s": stop_after_s} if stopped else {}),
        "peak_pss_mib" if cgroup is None else "peak_anonymous_mib": round(peak / 2**20),
    }


def cgroup_stat(group: Path) -> dict[str, int]:
    return {k: int(v) for k, v in (line.split() for line in (group / "memory.stat").read_text().splitlines())}


def drop_page_cache() -> None:
    """Empty the page cache (root), so that every page a capped run maps is read, and charged,
    inside its cgroup: pages cached by the writer stay charged to the writer's group."""
    os.sync()
    Path("/proc/sys/vm/drop_caches").write_text("3\n")


def memory_cgroup(name: str, limit_bytes: int) -> Path:
    """A fresh cgroup-v1 memory group with `limit_bytes` for memory and, where the kernel
    accounts it, memory + swap (page cache counts, and is reclaimed, inside the limit)."""
    group = CGROUP_ROOT / name
    if group.exists():
        group.rmdir()
    group.mkdir()
    (group / "memory.limit_in_bytes").write_text(str(limit_bytes))
    swap = group / "memory.memsw.limit_in_bytes"
    if swap.exists():
        swap.write_text(str(limit_bytes))
    return group


def cgroup_peak(group: Path) -> dict:
    """The limit, the peak of what the group was charged (its anonymous memory and the page
    cache it read; the cache is reclaimed at the limit) and whether the OOM killer struck."""
    read = lambda name: int((group / name).read_text())  # noqa: E731
    return {"cgroup_limit_mib": round(read("memory.limit_in_bytes") / 2**20),
            "cgroup_peak_mib": round(read("memory.max_usage_in_bytes") / 2**20),
            "cgroup_failcnt": read("memory.failcnt"),
            "cgroup_oom_kills": int("oom_kill 1" in (group / "memory.oom_control").read_text())}  # fmt: skip


def write_stand_in_features(copy: Path, scratch: Path, seed: int = 0, chunk_rows: int = 16384) -> dict:
    """The encode stage's outputs for the copy's play data, made without rendering: fresh
    ResNet-18 encoders per camera, and per step each camera's pooled embedding (512) and
    layer4 map (512 x 3 x 3, float16) as fixed random projections of the state: the
    columns, dtypes, layout and size `encode` writes. The maps are built a chunk of rows
    at a time in memory-mapped files under `scratch`, then saved as `encode` saves them."""
    tables = read_play_tables(copy / f"data/02_intermediate/{DATASET}")
    states = column_to_numpy(tables.steps, "state").astype(np.float32)
    rows = len(states)
    config = VisualObservationConfig(map_stage="layer4")
    rng = np.random.default_rng(seed)
    columns = {
        "episode_index": tables.steps.column("episode_index"),
        "frame_index": tables.steps.column("frame_index"),
    }
    maps = {}
    scratch.mkdir(parents=True, exist_ok=True)
    for camera in config.cameras:
        pooled = rng.normal(size=(states.shape[1], EMBEDDING_DIM)).astype(np.float32)
        columns[embedding_column(camera)] = fixed_size_list(np.maximum(states @ pooled, 0.0))
        spatial = rng.normal(size=(states.shape[1], MAP_SHAPE[0] * MAP_SHAPE[1] * MAP_SHAPE[2])).astype(
            np.float32
        )
        maps[camera] = np.lib.format.open_memmap(
            scratch / f"{camera}.npy", "w+", MAP_DTYPE, (rows, *MAP_SHAPE)
        )
        for i in range(0, rows, chunk_rows):
            chunk = np.maximum(states[i : i + chunk_rows] @ spatial, 0.0).astype(MAP_DTYPE)
            maps[camera][i : i + chunk_rows] = chunk.reshape(-1, *MAP_SHAPE)
        maps[camera].flush()
    columns["proprio"] = fixed_size_list(
        proprio_features(states, config.proprio_indices, 1, config.proprio_encoding)
    )
    features = copy / f"data/04_feature/{DATASET}"
    write_mapped_table(pa.table(columns), features / "step_features.arrow")
    index = np.stack([tables.steps.column(k).to_numpy() for k in ("episode_index", "frame_index")], 1).astype(
        np.int64
    )
    FeatureMaps(config.map_stage, maps, index).save(features / "feature_maps")
    for camera in config.cameras:
        (scratch / f"{camera}.npy").unlink()
    byol = BYOLConfig()
    VisualEncoder({c: resnet18_backbone() for c in config.cameras}, {c: byol for c in config.cameras}, config,
                  {"stand_in": "fresh weights; features are random projections of the state"},
                  ).save(copy / f"data/06_models/{DATASET}/visual_encoder")  # fmt: skip

    def mib(path: Path) -> int:
        files = [path] if path.is_file() else [p for p in path.rglob("*") if p.is_file()]
        return round(sum(p.stat().st_size for p in files) / 2**20)

    return {"pooled_features_mib": mib(features / "step_features.arrow"), "feature_maps_mib": mib(features / "feature_maps"),
            "pooled_observation_matrix_mib": round(rows * config.obs_dim * 4 / 2**20)}  # fmt: skip


def scale(episodes: int, workdir: Path, log_rows, visual_cap: dict[str, float] | None, visual_only: bool = False,
          stop_after: dict[str, float] | None = None) -> list[dict]:  # fmt: skip
    copy = workdir / f"episodes_{episodes}"
    stop_after = stop_after or {}
    if not visual_only:
        fresh_copy(PROJECT, copy)
    rows = []
    ns = ["--namespaces", DATASET]
    stages = [
        (
            "collect",
            ["--pipelines", "collect", *ns, "--params", f"{DATASET}.collect.num_episodes={episodes}"],
        ),
        ("ingest", ["--pipelines", "ingest", *ns]),
        ("bins", ["--pipelines", "bins", *ns]),
        (
            "train, one epoch",
            ["--pipelines", "train", *ns, "--params", f"{DATASET}.train.optimization.epochs=1"],
        ),
    ]
    with open(copy / "scaling.log", "a") as log:
        for stage, args in stages if not visual_only else []:
            row = {"episodes": episodes, "stage": stage, **run_stage(copy, args, log)}
            if stage == "ingest":
                tables = read_play_tables(copy / f"data/02_intermediate/{DATASET}")
                row["steps"] = tables.steps.num_rows
                row["steps_shards"] = len(
                    list((copy / f"data/02_intermediate/{DATASET}/steps.parquet").iterdir())
                )
            if stage.startswith("train"):
                metrics = json.loads((copy / f"data/08_reporting/{DATASET}/train_metrics.json").read_text())
                row["epoch_wall_s"] = round(metrics["wall_s"], 1)
                row["samples_per_s"] = round(metrics["samples_per_s"])
            rows.append(log_rows(row))
        if visual_cap is not None:
            if not (copy / f"data/04_feature/{DATASET}/feature_maps/feature_maps.json").is_file():
                sizes = write_stand_in_features(copy, workdir / "maps_scratch")
                rows.append(log_rows({"episodes": episodes, "stage": "stand-in encode outputs", "wall_s": None,
                                      "peak_pss_mib": None, **sizes}))  # fmt: skip
            for env, what in (("base", "pooled embeddings"), ("keypoints", "keypoint heads on the maps")):
                # no resume
                shutil.rmtree(copy / f"data/06_models/{DATASET}/checkpoints_visual", ignore_errors=True)
                drop_page_cache()
                cap = visual_cap[env]
                group = memory_cgroup(f"cbet-scaling-{episodes}-{env}", int(cap * 2**30))
                try:
                    args = ["--env", env, "--pipelines", "train_visual", *ns,
                            "--params", f"{DATASET}.train_visual.optimization.epochs=1"]  # fmt: skip
                    row = {"episodes": episodes, "stage": f"train_visual ({what}), one epoch, capped", "cap_gib": cap,
                           **run_stage(copy, args, log, group, stop_after.get(env)), **cgroup_peak(group),
                           **training_progress(copy / "scaling.log")}  # fmt: skip
                    if "stopped_after_s" not in row:
                        metrics = json.loads(
                            (copy / f"data/08_reporting/{DATASET}/visual/train_metrics.json").read_text()
                        )
                        row["epoch_wall_s"] = round(metrics["wall_s"], 1)
                        row["samples_per_s"] = round(metrics["samples_per_s"])
                    rows.append(log_rows(row))
                finally:
                    group.rmdir()
    return rows


def markdown(rows: list[dict]) -> str:
    cells = []
    for r in rows:
        notes = {k: v for k, v in r.items() if k not in ("episodes", "stage", "wall_s", "peak_pss_mib")}
        peak = r.get("peak_pss_mib")
        cells.append([f"{r['episodes']:,}", r["stage"], r["wall_s"], "" if peak is None else f"{peak:,}",
                      ", ".join(f"{k} {v}" for k, v in notes.items())])  # fmt: skip
    return markdown_rows(["episodes", "stage", "wall s", "peak memory (PSS) MiB", "notes"], cells)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--episodes", type=int, nargs="+", default=[500, 2000, 5000])
    parser.add_argument("--workdir", type=Path, default=Path("/tmp/cbet-scaling"))
    parser.add_argument(
        "--visual-cap-gib",
        type=float,
        default=None,
        help="run train_visual on the largest size inside a memory cgroup of this many GiB",
    )
    parser.add_argument(
        "--keypoints-cap-gib", type=float, default=None, help="the keypoint run's cap (default: the same)"
    )
    parser.add_argument(
        "--stop-after-s",
        type=float,
        default=None,
        help="stop each capped run after this long and report its progress (an epoch whose data "
        "exceed the page cache is disk-bound)",
    )
    parser.add_argument(
        "--visual-only",
        action="store_true",
        help="only the capped train_visual runs, in the largest size's copy from an earlier run",
    )
    parser.add_argument("--output", type=Path, default=PROJECT / "data/08_reporting/scaling.jsonl")
    args = parser.parse_args(argv)
    args.workdir.mkdir(parents=True, exist_ok=True)
    args.output.parent.mkdir(parents=True, exist_ok=True)

    def log_rows(row: dict) -> dict:
        print(json.dumps(row), flush=True)
        with open(args.output, "a") as f:
            f.write(json.dumps(row) + "\n")
        return row

    rows = []
    sizes = sorted(args.episodes)[-1:] if args.visual_only else sorted(args.episodes)
    for i, n in enumerate(sizes):
        last = i == len(sizes) - 1
        caps = {"base": args.visual_cap_gib, "keypoints": args.keypoints_cap_gib or args.visual_cap_gib}
        stop = {"base": args.stop_after_s, "keypoints": args.stop_after_s} if args.stop_after_s else {}
        rows += scale(
            n, args.workdir, log_rows, caps if last and args.visual_cap_gib else None, args.visual_only, stop
        )
    print(markdown(rows))


if __name__ == "__main__":
    sys.exit(main())
