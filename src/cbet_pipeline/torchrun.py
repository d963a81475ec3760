"""The train stage under `torchrun`, for data-parallel training across machines.

The same training function as `kedro run --pipelines train`, on the same parameters and
catalog (read through Kedro's config loader and data catalog, without `kedro run`): every
rank trains its share, rank 0 writes the policy where the catalog keeps it and logs the run
to MLflow. One machine, two workers; two machines of eight (run on each, `--node-rank` 0, 1):

    torchrun --nproc-per-node 2 -m cbet_pipeline.torchrun --dataset blockpush
    torchrun --nnodes 2 --node-rank 0 --nproc-per-node 8 --rdzv-backend c10d \\
        --rdzv-endpoint host0:29400 --rdzv-id cbet-1 -m cbet_pipeline.torchrun --dataset blockpush

Every node needs the ingested tables and the action bins (`dvc pull` or `dvc repro bins@...`).
"""

from __future__ import annotations

import argparse
import os
from contextlib import nullcontext
from pathlib import Path

import mlflow
import torch.distributed as dist
from kedro.framework.session import KedroSession
from kedro.framework.startup import bootstrap_project

from cbet_pipeline.distributed import process_group_backend
from cbet_pipeline.pipelines.train.nodes import train_policy
from cbet_pipeline.pipelines.train.pipeline import TRAIN_OUTPUTS


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--dataset", default="blockpush")
    parser.add_argument("--env", default=None, help="Kedro environment over conf/base (e.g. tiny)")
    parser.add_argument("--project", type=Path, default=Path.cwd())
    args = parser.parse_args(argv)
    if "RANK" not in os.environ:
        parser.error("run it under torchrun, which sets RANK, WORLD_SIZE and the rendezvous")
    dist.init_process_group(process_group_backend())
    try:
        bootstrap_project(args.project)
        with KedroSession.create(project_path=args.project, env=args.env) as session:
            context = session.load_context()  # kedro-mlflow's hook points MLflow at the project's store
            catalog, params = context.catalog, context.params[args.dataset]["train"]
            tables = catalog.load(f"{args.dataset}.play_tables")
            bins = catalog.load(f"{args.dataset}.action_bins")
            checkpoint = catalog.load(f"{args.dataset}.cbet_checkpoint")
            main_rank = dist.get_rank() == 0
            run = mlflow.start_run(run_name=f"torchrun train {args.dataset}") if main_rank else nullcontext()
            with run:
                task = catalog.load(f"{args.dataset}.dataset_description")
                outputs = train_policy(task, tables, bins, checkpoint, params)
                if main_rank:  # what the train node's outputs are, saved where the catalog keeps them
                    for name, value in zip(TRAIN_OUTPUTS, outputs, strict=True):
                        catalog.save(f"{args.dataset}.{name}", value)
                    mlflow.set_tags({"world_size": str(dist.get_world_size()), "launcher": "torchrun"})
    finally:
        dist.destroy_process_group()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
