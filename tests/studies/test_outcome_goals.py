"""The outcome-goal study's tables from saved rollouts (no rollouts of its own)."""

import numpy as np
import pandas as pd
import pytest

from studies.outcome_goals import playable_table, run_scores

pytestmark = pytest.mark.slow  # the studies' own pieces (studies/), not the library's


def _rollouts() -> pd.DataFrame:
    rows = [("heldout", g, "episode_1", s) for g, s in ((0, 4.0), (0, 2.0), (1, 3.0), (1, 3.0))]
    rows += [("playable", 0, "a+b@episode_1", 2.0), ("playable", 1, "a+c@episode_2", 4.0),
             ("playable_unconditional", 0, "a+b@episode_1", 1.0)]  # fmt: skip
    return pd.DataFrame(rows, columns=["run", "goal_index", "goal_episode", "score"])


def test_scores_count_each_goal_once_and_the_playable_table_names_outcomes():
    scores = run_scores(_rollouts())
    assert list(scores.index) == ["heldout", "playable", "playable_unconditional"]
    assert scores.loc["heldout", "score"] == 3.0 and scores.loc["heldout", "goals"] == 2
    assert scores.loc["heldout", "ci95_low"] == scores.loc["heldout", "ci95_high"] == 3.0  # both goals 3.0
    assert np.isnan(scores.loc["playable_unconditional", "ci95_low"])  # one goal: no interval
    table = playable_table({"m": _rollouts()}, pd.Series({"a+b": True, "a+c": False}))
    assert table.loc["a+c", "m"] == 4.0 and not table.loc["a+c", "in_training_play"]
    assert table.loc["a+b", "m (goal removed)"] == 1.0
