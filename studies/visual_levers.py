"""Levers of a visual chain's policy, each trained and evaluated as a user would run it.

    python -m studies.visual_levers --root . --dataset kitchen_visual \
        --lever repeat32=kitchen_visual.train_visual.proprio_repeat=32 \
        --lever epochs5=kitchen_visual.train_visual.optimization.epochs=5
    python -m studies.visual_levers --root . --from encode --lever byol400=kitchen_visual.encode.training.steps=400
    python -m studies.visual_levers --root . --from collect \
        --lever px112=kitchen_visual.collect.camera_size=112,kitchen_visual.evaluate_visual.camera_size=112

A lever is `name=params`: the `--params` of `kedro run --pipelines train_visual,evaluate_visual`
(from `--from encode` for BYOL steps and the like; from `--from collect` for what the recordings
change: resolution, data size) in a fresh copy of the committed tree (`git archive HEAD`) holding
what the root's stages before the first wrote as hard links, one lever at a time on an otherwise
idle machine. The evaluation is the stage's held-out goals alone (the unseen conditionings of
the visual kitchen; `--full` runs every reference the stage's parameters ask for): a lever is
read against the root's own `evaluate_visual` on the same goals, which rolls them out first and
from the same seeds. Prints one JSON line per lever (its scores per goal kind, the training's
last validation loss and seconds) and, where the dataset has them, the benchmark's tables.
Sampling temperature needs no training: `studies.sampling_temperature --heldout-only`.
"""

from __future__ import annotations

import argparse
import json
import shutil
import tempfile
from pathlib import Path

from studies.records import RecordLines
from studies.training_schedule import input_folders, run_in_copy

# What train_visual and evaluate_visual read that the stages before them wrote; an encoder
# lever (BYOL steps, augmentation) runs the encode stage too, a recording lever every stage.
INPUTS = ("data/01_raw/{d}", "data/02_intermediate/{d}", "data/04_feature/{d}",
          "data/06_models/{d}/visual_encoder", "data/06_models/{d}/bins")  # fmt: skip
ENCODE_INPUTS = ("data/01_raw/{d}", "data/02_intermediate/{d}", "data/06_models/{d}/bins")
# The first stage run -> (the pipelines run, the root's folders they read).
STARTS = {
    "train_visual": ("train_visual,evaluate_visual", INPUTS),
    "encode": ("encode,train_visual,evaluate_visual", ENCODE_INPUTS),
    "collect": ("collect,ingest,encode,bins,train_visual,evaluate_visual", ()),
}
# The held-out goals alone: no training-goal run, no goal-removed or scripted reference, no videos.
HELDOUT_ONLY = {"train_reference": "false", "unconditional_reference": "false",
                "scripted_reference": "false", "videos": "0", "outcome_videos": "false"}  # fmt: skip


def parse_lever(text: str) -> tuple[str, str]:
    """`name=params` -> (name, params); params may be empty (the committed settings)."""
    name, sep, params = text.partition("=")
    if not sep or not name.isidentifier():
        raise argparse.ArgumentTypeError(
            f"a lever is name=params (a name that is an identifier), got {text!r}"
        )
    return name, params


def lever_params(dataset: str, params: str, full: bool) -> str:
    """The lever's `--params`, with the evaluation cut to the held-out goals unless `full`."""
    evaluation = [] if full else [f"{dataset}.evaluate_visual.{k}={v}" for k, v in HELDOUT_ONLY.items()]
    return ",".join([p for p in params.split(",") if p] + evaluation)


def encoder_agreement(path: Path) -> dict[str, float]:
    """How often a held-out frame's nearest neighbour agrees on each task's state, per task."""
    prefix = "diagnostic.all_cameras."
    metrics = json.loads(path.read_text())
    return {k.removeprefix(prefix): v for k, v in metrics.items()
            if k.startswith(prefix + "nn_") and k.endswith("_agreement")}  # fmt: skip


def run_lever(root: Path, copy: Path, dataset: str, name: str, params: str, log,
              start: str = "train_visual") -> tuple[dict, str]:  # fmt: skip
    """Train and evaluate once in `copy` (made fresh from `root`), running the stages from
    `start` on: the lever's row and its tables."""
    pipelines, inputs = STARTS[start]
    command = ["kedro", "run", "--pipelines", pipelines, "--namespaces", dataset]
    command += ["--params", params] if params else []
    wall_s = run_in_copy(root, copy, input_folders(root, dataset, inputs, "train_visual"), command, log)
    reporting = copy / "data/08_reporting" / dataset / "visual"
    train = json.loads((reporting / "train_metrics.json").read_text())
    history = json.loads((reporting / "train_history.json").read_text())
    scores = json.loads((reporting / "evaluation_metrics.json").read_text())
    row = {
        "lever": name,
        "params": params,
        # the scores, and how much of what the policy did its goal asked for (a policy running one
        # routine in every rollout scores on goals its routine covers: extra tasks are free)
        **{k: v for k, v in scores.items() if k.endswith(("goal_score", "extra_tasks", "goal_selectivity"))},
        # an encoder's lever: the paper's failure analysis of its embeddings (both cameras')
        **(encoder_agreement(reporting / "encode_metrics.json") if start != "train_visual" else {}),
        "final_validation_loss": history[-1].get("validation_loss"),
        "train_wall_s": round(train["wall_s"], 1),
        "train_and_evaluate_wall_s": round(wall_s, 1),
    }
    return row, (reporting / "evaluation_mode_confusion.md").read_text()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--root", type=Path, default=Path.cwd(), help="a project that has run train_visual")
    parser.add_argument("--dataset", default="kitchen_visual")
    parser.add_argument("--lever", type=parse_lever, action="append", required=True, help="name=params")
    parser.add_argument(
        "--full", action="store_true", help="every run the evaluate_visual parameters ask for"
    )
    parser.add_argument(
        "--workdir", type=Path, default=None, help="where the copies go (default: a temporary folder)"
    )
    parser.add_argument(
        "--from", dest="start", choices=STARTS, default="train_visual",
        help="the first stage run: encode for encoder levers, collect for recording levers",
    )  # fmt: skip
    parser.add_argument("--keep", action="store_true", help="keep each copy (<workdir>/<lever>)")
    parser.add_argument("--out", type=Path, default=None, help="also write the JSON lines here")
    args = parser.parse_args(argv)
    root = args.root.resolve()
    # a missing input fails before the first copy, not after a training
    input_folders(root, args.dataset, STARTS[args.start][1], "train_visual")
    workdir = args.workdir or Path(tempfile.mkdtemp(prefix="visual-levers-"))
    workdir.mkdir(parents=True, exist_ok=True)
    lines = RecordLines()
    with open(workdir / "visual_levers.log", "a") as log:
        for name, params in args.lever:
            copy = workdir / name
            row, tables = run_lever(
                root,
                copy,
                args.dataset,
                name,
                lever_params(args.dataset, params, args.full),
                log,
                args.start,
            )
            lines.add(row)
            print(f"\n## {name}\n\n{tables}", flush=True)
            if not args.keep:
                shutil.rmtree(copy)
    lines.write(args.out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
