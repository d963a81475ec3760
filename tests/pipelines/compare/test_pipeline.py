from cbet_pipeline.comparison import summarize
from cbet_pipeline.pipelines.compare.pipeline import create_goals_pipeline, create_method_pipeline
from tests.pipelines.conftest import run_in_memory
from tests.toy_dataset import TOY


def test_compare_runs_a_method_over_seeds_on_shared_goal_sets(ingested, binned, params, work):
    goals = run_in_memory(create_goals_pipeline(), {"dataset_description": TOY, "play_tables": ingested["play_tables"],
                                                    "params:compare": params["compare"]})  # fmt: skip
    assert set(goals["compare_goal_sets"]) == {"heldout", "train"}
    inputs = {"dataset_description": TOY, "play_tables": ingested["play_tables"], "action_bins": binned["action_bins"],
              "compare_goal_sets": goals["compare_goal_sets"], "compare_gcbc_dir": work / "compare" / "gcbc",
              "params:train": params["train"],
              "params:compare": params["compare"]}  # fmt: skip
    result = run_in_memory(create_method_pipeline("gcbc"), inputs)["compare_gcbc_results"]
    assert result["method"] == "gcbc" and len(result["seeds"]) == len(params["compare"]["common"]["seeds"])
    assert all(0 <= s["metrics"]["heldout_goal_score"] <= TOY.max_score for s in result["seeds"])
    # resumed: nothing to train
    again = run_in_memory(create_method_pipeline("gcbc"), inputs)["compare_gcbc_results"]
    assert [s["run_id"] for s in again["seeds"]] == [s["run_id"] for s in result["seeds"]]
    assert all((work / "compare" / "gcbc" / f"seed{s['seed']}" / "policy").is_dir() for s in again["seeds"])
    table, markdown, _, metrics, parent = summarize((again,), params["compare"]["common"]["seeds"], {"gcbc": 0.04},
                                                    "toy", TOY.max_score)  # fmt: skip
    assert parent == result["parent_run_id"] and list(table["method"]) == ["gcbc"]
    mean = sum(s["metrics"]["heldout_goal_score"] for s in result["seeds"]) / len(result["seeds"])
    assert abs(metrics["gcbc.heldout_goal_score"] - mean) < 1e-9 and "| gcbc |" in markdown
