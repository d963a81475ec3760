import math

import matplotlib.pyplot as plt
import numpy as np
import pytest

from cbet_pipeline.envs.registry import dataset_description
from cbet_pipeline.evaluation import (
    GoalSet,
    RolloutResult,
    confusion_columns,
    confusion_frame,
    entropy_bits,
    mode_confusion,
    plot_mode_confusion,
    plot_trajectories,
    summarize,
)
from cbet_pipeline.evaluation.metrics import condition_outcomes

BLOCKPUSH = dataset_description("blockpush")
MODES = BLOCKPUSH.num_modes


def _result() -> RolloutResult:
    """Six rollouts of three goals, outcomes chosen by hand."""
    return RolloutResult(
        goal_index=[0, 0, 1, 1, 2, 2],
        goal_mode=[0, 0, 1, 1, 3, 3],
        goal_outcome=[[0, 1], [0, 1], [1, 0], [1, 0], [1, 0], [1, 0]],
        outcome=[[0, 1], [0, -1], [0, 1], [1, 0], [-1, -1], [1, 0]],
        score=[1.0, 0.5, 0.0, 1.0, 0.0, 1.0],
        steps=[50, 300, 80, 60, 300, 70],
        achieved_mode=[0, -1, 2, 1, -1, 1],
        wall_s=2.0,
        split="validation",
        outcome_names=BLOCKPUSH.outcome_names,
        trace=np.zeros((6, 301, 4), dtype=np.float32),
    )


def test_summarize_on_a_hand_made_result():
    m = summarize(_result(), MODES, prefix="heldout")
    assert m["heldout_goal_score"] == pytest.approx(3.5 / 6)
    assert m["heldout_success_rate"] == pytest.approx(3 / 6)
    assert m["heldout_mode0_score"] == pytest.approx(0.75)
    assert m["heldout_mode1_score"] == pytest.approx(0.5)
    assert math.isnan(m["heldout_mode2_score"])  # no goal of mode 2
    assert m["heldout_mode3_score"] == pytest.approx(0.5)
    # achieved modes without -1: {0: 1, 2: 1, 1: 2} -> p = (1/4, 1/2, 1/4) -> 1.5 bits
    assert m["heldout_mode_entropy"] == pytest.approx(1.5)
    assert m["heldout_mode_match_rate"] == pytest.approx(2 / 6)
    assert m["heldout_no_mode_rate"] == pytest.approx(2 / 6)
    assert m["heldout_env_steps_per_s"] == pytest.approx(860 / 2.0)
    assert all(isinstance(v, float) for v in m.values())
    assert "train_goal_score" in summarize(_result(), MODES, prefix="train")
    table = _result().to_frame()
    assert len(table) == 6 and table["score"].tolist() == [1.0, 0.5, 0.0, 1.0, 0.0, 1.0]
    assert table["achieved_mode"].tolist() == [0, -1, 2, 1, -1, 1]
    assert table["block1_target"].tolist() == [1, -1, 1, 0, -1, 0]  # outcome columns keep their names
    assert m["heldout_goal_fraction"] == m["heldout_goal_score"]  # block push scores out of 1


def test_probe_motion_reads_how_fast_each_rollout_moved_early_and_late():
    result = _result()
    # rollout 1 (300 steps): 0.2 per step along one probe dim for 100 steps, then 0.05; frozen after its end
    result.trace[1, 1:, 0] = np.cumsum(np.r_[np.full(100, 0.2), np.full(200, 0.05)])
    table = result.to_frame()
    assert table["probe_motion_start"][1] == pytest.approx(0.2) and table["probe_motion_end"][
        1
    ] == pytest.approx(0.05)
    assert table["probe_motion_start"][0] == 0.0  # a rollout that did not move


def test_entropy_of_known_distributions():
    assert entropy_bits(np.array([0, 1, 2, 3] * 5), 4) == pytest.approx(2.0)
    assert entropy_bits(np.array([2, 2, 2, -1]), 4) == 0.0
    assert entropy_bits(np.array([0, 0, 1, 1, -1, -1]), 4) == pytest.approx(1.0)
    assert math.isnan(entropy_bits(np.array([-1, -1]), 4))


def test_mode_confusion_counts():
    matrix = mode_confusion(_result(), MODES)
    expected = np.zeros((4, 5), dtype=np.int64)
    expected[0, 0] = 1  # goal mode 0 achieved 0
    expected[0, 4] = 1  # goal mode 0, no mode
    expected[1, 2] = 1
    expected[1, 1] = 1
    expected[3, 4] = 1
    expected[3, 1] = 1
    np.testing.assert_array_equal(matrix, expected)
    frame = confusion_frame(matrix, BLOCKPUSH.mode_names)
    assert list(frame.columns) == ["goal_mode", "goal_mode_name", *confusion_columns(MODES), "total"]
    assert frame["total"].tolist() == [2, 2, 0, 2]
    assert frame.loc[0, "none"] == 1
    assert "mode0" in frame.to_csv(index=False)
    with pytest.raises(ValueError):
        confusion_frame(np.zeros((4, 4)), BLOCKPUSH.mode_names)


def test_plots_render(tmp_path):
    result = _result()
    goal_state = np.zeros((3, 3, 16), dtype=np.float32)
    goal_state[..., [10, 11, 13, 14]] = [0.3, 0.2, 0.5, 0.2]
    goals = GoalSet(
        split="validation", episode_index=[0, 1, 2], episode_name=["a", "b", "c"], seed=[1, 2, 3],
        states=goal_state, outcome=[[0, 1], [1, 0], [1, 0]], mode=[0, 1, 3],
        initial_state=goal_state[:, 0],
    )  # fmt: skip
    fig = plot_trajectories(result, goals, BLOCKPUSH, max_rollouts=5)
    assert sum(ax.axison for ax in fig.axes) == 5
    fig.savefig(tmp_path / "paths.png")
    fig2 = plot_mode_confusion(mode_confusion(result, MODES), BLOCKPUSH.mode_names)
    fig2.savefig(tmp_path / "confusion.png")
    assert (tmp_path / "paths.png").stat().st_size > 0 and (tmp_path / "confusion.png").stat().st_size > 0
    plt.close("all")


def test_goal_kinds_without_modes_count_each_outcome_their_goals_show():
    """The visual kitchen's tables: a single-task kind's successes, a pair's tasks one by one."""
    tasks = ("microwave", "kettle", "hinge_cabinet")
    result = RolloutResult(
        goal_index=[0, 0, 1, 1],
        goal_mode=[-1] * 4,
        goal_outcome=[[1, 0, 0], [1, 0, 0], [0, 1, 1], [0, 1, 1]],
        outcome=[[1, 1, 0], [0, 0, 0], [0, 1, 1], [1, 1, 0]],  # the extra kettle and microwave go uncounted
        score=[1.0, 0.0, 2.0, 1.0],
        steps=[300] * 4,
        achieved_mode=[-1] * 4,
        wall_s=1.0,
        split="validation",
        outcome_names=tasks,
    )
    table = condition_outcomes(result, ["microwave_door", "oven_then_pot"])
    assert table.loc["microwave_door", "microwave"] == 1 and table.loc["microwave_door", "kettle"] == 0
    assert table.loc["oven_then_pot", ["kettle", "hinge_cabinet"]].tolist() == [2, 1]
    assert table.loc["oven_then_pot", "microwave"] == 0 and table["rollouts"].tolist() == [2, 2]
    assert table["score_sum"].tolist() == [1.0, 3.0] and table.loc["oven_then_pot", "score"] == 1.5
