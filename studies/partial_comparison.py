"""The comparison table of the methods that have run, before every method has.

    python -m studies.partial_comparison --root /work/kit --dataset kitchen --methods wgcsl ril play_lmp
    python -m studies.partial_comparison --root /work/kv --dataset kitchen_visual --stage compare_visual \
        --methods cbet cbet_unimodal bet

`compare_summary` needs every method of `parameters_compare.yml` (its inputs are each method's
results), and a full comparison of one dataset takes hours on 2 cores. This builds the same
table from the same MLflow child runs (the stage's own `summarize_comparison`: 95% Student-t intervals
over seeds, the paper's score beside) for the methods whose `compare_method` stage has
finished in `ROOT`, prints its Markdown and writes it and the chart to
`data/08_reporting/<dataset>/compare/partial_comparison.{md,png}`. The parent run's note is
the partial table until `compare_summary` runs. `--stage compare_visual` does the same for the
comparison on camera features (`compare_visual_summary`'s table, with the dataset's per-kind
tables: the visual kitchen's Tables 4 and 5 per method).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import mlflow
from kedro.config import OmegaConfigLoader

from cbet_pipeline.envs.registry import dataset_description
from cbet_pipeline.pipelines.compare.nodes import summarize_comparison, summarize_visual_comparison
from cbet_pipeline.settings import CONFIG_LOADER_ARGS


def partial_table(root: Path, dataset: str, methods: list[str], stage: str = "compare") -> tuple[str, object]:
    """The Markdown table and chart of `methods` in `root`'s comparison (`stage`: compare or
    compare_visual) of `dataset`."""
    params = OmegaConfigLoader(str(root / "conf"), **CONFIG_LOADER_ARGS)["parameters"][dataset][stage]
    outputs = root / "data/07_model_output" / dataset / stage
    results = []
    for method in methods:
        path = outputs / method / "results.json"
        if not path.exists():
            raise FileNotFoundError(f"{path}: {stage}_method@{dataset}-{method} has not run in {root}")
        results.append(json.loads(path.read_text()))
    task = dataset_description(dataset)
    if stage == "compare":
        _, markdown, figure, _, _ = summarize_comparison(task, params, *results)
    else:
        goal_sets = json.loads((outputs / "goal_sets.json").read_text())
        _, markdown, figure, _, _ = summarize_visual_comparison(task, params, goal_sets, *results)
    return markdown, figure


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--root", type=Path, default=Path("."), help="the project whose stages ran")
    parser.add_argument("--dataset", default="kitchen")
    parser.add_argument("--methods", nargs="+", required=True)
    parser.add_argument("--stage", choices=("compare", "compare_visual"), default="compare")
    parser.add_argument("--tracking-uri", default=None, help="default: ROOT/mlflow.db, the project's store")
    args = parser.parse_args(argv)
    root = args.root.resolve()
    mlflow.set_tracking_uri(args.tracking_uri or f"sqlite:///{root / 'mlflow.db'}")  # the project's store
    markdown, figure = partial_table(root, args.dataset, args.methods, args.stage)
    out = root / "data/08_reporting" / args.dataset / args.stage
    out.mkdir(parents=True, exist_ok=True)
    (out / "partial_comparison.md").write_text(markdown + "\n")
    figure.savefig(out / "partial_comparison.png", dpi=110)
    print(markdown)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
