from pathlib import Path

import mlflow
import pytest
from mlflow.tracking import MlflowClient

from cbet_pipeline.evaluation.goals import GoalSet
from cbet_pipeline.pipelines import evaluate
from tests.pipelines.conftest import logged_videos, run_in_memory
from tests.toy_dataset import TOY

pytestmark = pytest.mark.slow  # its fixture trains, then rolls out (about 9 s alone)


def test_evaluate_selects_goal_sets_then_rolls_out_on_them(ingested, trained, params, work):
    inputs = {"dataset_description": TOY, "cbet_policy": trained["cbet_policy"], "play_tables": ingested["play_tables"],
              "evaluation_video_dir": work / "videos", "params:evaluate": params["evaluate"]}  # fmt: skip
    with mlflow.start_run(run_name="evaluate") as run:
        out = run_in_memory(evaluate.create_pipeline(), inputs, logged_videos("evaluation_videos"))
    heldout = out["heldout_goal_set"]
    assert isinstance(heldout, GoalSet) and heldout.split == "validation" and len(heldout) >= 1
    metrics = out["evaluation_metrics"]
    assert metrics["heldout_goal_fraction"] == pytest.approx(metrics["heldout_goal_score"] / TOY.max_score)
    assert metrics["heldout_mode_match_rate"] is None  # the toy has no play modes
    assert (
        len(out["evaluation_rollouts"])
        == metrics["heldout_rollouts"] + metrics["train_rollouts"] + (metrics["unconditional_rollouts"])
    )
    videos = sorted(p.name for p in (work / "videos" / "heldout").glob("*.mp4"))
    assert videos  # written where the stage's folder is, and logged to its run by the catalog dataset
    logged = MlflowClient().list_artifacts(run.info.run_id, "videos/heldout")
    assert sorted(Path(a.path).name for a in logged) == videos
