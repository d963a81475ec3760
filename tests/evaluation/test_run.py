"""The evaluate stage's library call: both goal sets, the goal-removed reference, reports."""

import numpy as np

from cbet_pipeline.envs.registry import dataset_description
from cbet_pipeline.evaluation.run import EvaluateConfig, evaluate_goal_conditioned, markdown_table
from tests.evaluation.policies import GoalSteeringPolicy

BLOCKPUSH = dataset_description("blockpush")


def test_evaluation_reports_both_goal_sets_and_the_reference(tiny_dataset, tmp_path):
    config = EvaluateConfig(
        num_goals=3,
        rollouts_per_goal=2,
        max_steps=200,
        workers=1,
        videos=1,
        camera_size=32,
        unconditional_rollouts_per_goal=1,
        outcome_goals=True,
        playable_rollouts_per_goal=1,
    )
    report = evaluate_goal_conditioned(
        GoalSteeringPolicy(),
        BLOCKPUSH,
        tiny_dataset.steps,
        tiny_dataset.episodes,
        config,
        tmp_path / "videos",
    )
    m = report.metrics
    assert report.goal_sets["heldout"].split == "validation" and report.goal_sets["train"].split == "train"
    assert not set(report.goal_sets["heldout"].episode_name) & set(report.goal_sets["train"].episode_name)
    assert m["heldout_goal_score"] >= 0.8 and m["train_goal_score"] >= 0.8  # a goal-following policy
    assert "unconditional_goal_score" in m and m["env_steps_per_s"] > 0
    assert m["heldout_rollouts"] == 2 * len(report.goal_sets["heldout"])
    assert m["unconditional_rollouts"] == len(report.goal_sets["heldout"])  # the reference's own count
    # goals by outcome: the held-out goals with each block at its target's centre, and both assignments
    assert m["outcome_goal_score"] >= 0.8 and m["outcome_rollouts"] == m["heldout_rollouts"]
    outcome_goals = report.goal_sets["outcome"]
    np.testing.assert_array_equal(outcome_goals.outcome, report.goal_sets["heldout"].outcome)
    np.testing.assert_allclose(outcome_goals.states[:, -1, [0, 1]], outcome_goals.states[:, -1, [10, 11]]
                               * (outcome_goals.outcome[:, :1] == 0) + outcome_goals.states[:, -1, [13, 14]]
                               * (outcome_goals.outcome[:, :1] == 1))  # fmt: skip
    table = report.outcome_tables["playable"]
    assert list(table.index) == ["block0_target=0,block1_target=1", "block0_target=1,block1_target=0"]
    assert (table["rollouts"] == 1).all() and table["in_training_play"].all()
    assert m["playable_goal_score"] >= 0.5 and np.isnan(m["playable_unseen_goal_score"])
    assert "playable_unconditional_goal_score" in m
    frame = report.rollouts_frame()
    assert set(frame["run"]) == {
        "heldout",
        "train",
        "unconditional",
        "outcome",
        "playable",
        "playable_unconditional",
    }
    assert frame["goal_episode"].str.contains("episode_").all()
    assert np.isclose(frame[frame.run == "heldout"]["score"].mean(), m["heldout_goal_score"])
    md = report.confusion_markdown()
    assert md.count("## ") == 7 and "| mode0 |" in md and "goals by outcome" in md
    for run in ("heldout", "train", "unconditional", "outcome"):
        assert len(list((tmp_path / "videos" / run).glob("*.mp4"))) == 1


def test_markdown_table_formats_floats_and_index():
    import pandas as pd

    df = pd.DataFrame({"a": [1, 2], "b": [0.5, 0.25]}, index=pd.Index(["x", "y"], name="row"))
    assert markdown_table(df).splitlines() == [
        "| row | a | b |",
        "|---|---|---|",
        "| x | 1 | 0.500 |",
        "| y | 2 | 0.250 |",
    ]
