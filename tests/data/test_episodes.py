"""The episodes view: rows of a split, last rows, and one split vocabulary."""

import numpy as np
import pyarrow as pa
import pytest

from cbet_pipeline.data.episodes import Episodes


def _episodes() -> pa.Table:
    return pa.table({
        "episode_index": pa.array([0, 1, 2], pa.int32()), "episode_name": ["a", "b", "c"],
        "first_row": [0, 3, 5], "length": [3, 2, 4], "split": ["train", "validation", "train"],
        "mode": pa.array([2, -1, 0], pa.int32()),
    })  # fmt: skip


def test_rows_last_rows_and_positions():
    view = Episodes.of(_episodes())
    np.testing.assert_array_equal(view.rows(view.in_split("train")), [0, 1, 2, 5, 6, 7, 8])
    np.testing.assert_array_equal(view.row_mask("validation", 9), [0, 0, 0, 1, 1, 0, 0, 0, 0])
    np.testing.assert_array_equal(view.last_rows(np.array([0, 2]), 2), [[1, 2], [7, 8]])
    np.testing.assert_array_equal(view.positions_of([2, 0]), [2, 0])
    np.testing.assert_array_equal(view.mode, [2, -1, 0])
    assert len(view.rows(np.zeros(3, bool))) == 0


def test_unknown_split_and_episode_are_refused():
    view = Episodes.of(_episodes())
    with pytest.raises(ValueError, match="split must be one of"):
        view.in_split("heldout")  # the goal set's name, not a split
    with pytest.raises(KeyError, match="episode_index 7"):
        view.positions_of([7])


def test_labels_are_the_recorders_vectors_or_else_the_mode_one_hot():
    view = Episodes.of(_episodes())
    np.testing.assert_array_equal(view.labels(3), [[0, 0, 1], [0, 0, 0], [1, 0, 0]])  # no label column: modes
    labelled = _episodes().append_column("label", pa.FixedSizeListArray.from_arrays(
        pa.array(np.arange(6, dtype=np.float32)), 2))  # fmt: skip
    view = Episodes.of(labelled)
    np.testing.assert_array_equal(view.labels(2, np.array([2, 0])), [[4, 5], [0, 1]])
    np.testing.assert_array_equal(view.labels(2, view.in_split("validation")), [[2, 3]])
