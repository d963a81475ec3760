"""`python -m cbet_pipeline.report [--dataset blockpush]`: print what the main job produced for
one dataset and where it lies. Fields a dataset does not report (play modes) are left out."""

from __future__ import annotations

import argparse
import logging
from pathlib import Path

from kedro.framework.session import KedroSession
from kedro.framework.startup import bootstrap_project

from cbet_pipeline.envs.registry import dataset_description
from cbet_pipeline.tracking.lineage import dataset_path

# (catalog entry, title, metrics to show with their format)
SECTIONS = [
    (
        "collect_metrics",
        "collect: scripted play in the simulator",
        [
            ("episodes", "{:.0f}"),
            ("steps", "{:.0f}"),
            ("steps_per_s", "{:.0f}"),
            ("push_completion", "{:.3f}"),
            ("plan_completion", "{:.3f}"),
            ("all_tasks_rate", "{:.3f}"),
            ("success_rate", "{:.3f}"),
            ("left_episodes", "{:.0f}"),
            ("right_episodes", "{:.0f}"),
            ("mean_episode_length", "{:.1f}"),
            ("mode0_success", "{:.2f}"),
            ("mode1_success", "{:.2f}"),
            ("mode2_success", "{:.2f}"),
            ("mode3_success", "{:.2f}"),
        ],
    ),
    (
        "ingest_metrics",
        "ingest: raw recordings -> Parquet",
        [
            ("episodes", "{:.0f}"),
            ("frames", "{:.0f}"),
            ("bad_episodes", "{:.0f}"),
            ("train_episodes", "{:.0f}"),
            ("validation_episodes", "{:.0f}"),
            ("frames_per_s", "{:.0f}"),
        ],
    ),
    (
        "evaluation_metrics",
        "evaluate: goal-conditioned rollouts of C-BeT in the simulator",
        [
            ("heldout_goal_score", "{:.3f}"),
            ("heldout_goal_fraction", "{:.3f}"),
            ("train_goal_score", "{:.3f}"),
            ("unconditional_goal_score", "{:.3f}"),
            ("scripted_goal_score", "{:.3f}"),
            ("heldout_success_rate", "{:.3f}"),
            ("heldout_extra_tasks", "{:.2f}"),
            ("heldout_goal_selectivity", "{:.3f}"),
            ("heldout_order_match_rate", "{:.3f}"),
            ("heldout_mode_match_rate", "{:.3f}"),
            ("heldout_mode_entropy", "{:.3f}"),
            ("heldout_route_goal_score", "{:.3f}"),
            ("heldout_goal_area_goal_score", "{:.3f}"),
            ("unconditional_route_goal_score", "{:.3f}"),
            ("outcome_goal_score", "{:.3f}"),
            ("playable_goal_score", "{:.3f}"),
            ("playable_unseen_goal_score", "{:.3f}"),
            ("playable_unconditional_goal_score", "{:.3f}"),
            ("heldout_rollouts", "{:.0f}"),
            ("env_steps_per_s", "{:.0f}"),
        ],
    ),
    (
        "visual_evaluation_metrics",
        "evaluate_visual: rollouts of the camera policy (frames rendered and encoded live)",
        [
            ("heldout_goal_score", "{:.3f}"),
            ("train_goal_score", "{:.3f}"),
            ("unconditional_goal_score", "{:.3f}"),
            ("heldout_route_goal_score", "{:.3f}"),
            ("heldout_goal_area_goal_score", "{:.3f}"),
            ("unconditional_route_goal_score", "{:.3f}"),
            ("heldout_mode_match_rate", "{:.3f}"),
            ("heldout_rollouts", "{:.0f}"),
            ("env_steps_per_s", "{:.0f}"),
        ],
    ),
]
OUTPUTS = [
    "raw_recordings",
    "play_tables",
    "play_data_plot",
    "action_bins",
    "cbet_policy",
    "train_loss_plot",
    "evaluation_metrics",
    "heldout_goal_set",
    "evaluation_trajectory_plot",
    "evaluation_video_dir",
    "visual_cbet_policy",
    "visual_evaluation_metrics",
    "visual_evaluation_video_dir",
    "visual_scenes_metrics",
]


def _where(catalog, name: str) -> str:
    path = dataset_path(catalog, name)
    return "?" if path is None else str(path)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--env", default=None, help="Kedro configuration environment")
    parser.add_argument("--dataset", default="blockpush", help="the dataset (Kedro namespace) to report")
    args = parser.parse_args(argv)
    project = Path.cwd()
    bootstrap_project(project)
    with KedroSession.create(project_path=project, env=args.env) as session:
        catalog = session.load_context().catalog
        logging.getLogger("kedro").setLevel(logging.WARNING)  # print the report, not the loading
        print(f"\n=== cbet-pipeline results: {args.dataset} ===")
        for entry, title, fields in SECTIONS:
            entry = f"{args.dataset}.{entry}"
            if not catalog.exists(entry):
                print(f"\n{title}: not run yet")
                continue
            metrics = catalog.load(entry)
            print(f"\n{title}")
            for key, fmt in fields:
                if key in metrics:  # None: undefined on this run (no rollout reached a mode)
                    value = "n/a" if metrics[key] is None else fmt.format(metrics[key])
                    print(f"  {key:<26} {value}")
        tables = f"{args.dataset}.visual_evaluation_mode_confusion"
        if dataset_description(args.dataset).kind_tables is not None and catalog.exists(tables):
            print(f"\nevaluate_visual by goal kind, the benchmark's tables ({_where(catalog, tables)})\n")
            print(catalog.load(tables))
        print("\nwhere the results are")
        for name in OUTPUTS:
            print(f"  {name:<26} {_where(catalog, f'{args.dataset}.{name}')}")
        print(
            "  MLflow runs                mlflow ui --backend-store-uri sqlite:///mlflow.db  (or: make mlflow-ui)"
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
