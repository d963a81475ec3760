"""The partial comparison names the stage that has not run rather than building a table without it."""

from __future__ import annotations

import pytest

from studies.partial_comparison import partial_table
from tests.toy_dataset import PROJECT_ROOT


def test_a_method_that_has_not_run_is_named(tmp_path):
    (tmp_path / "conf").symlink_to(PROJECT_ROOT / "conf")
    with pytest.raises(FileNotFoundError, match="compare_method@kitchen-wgcsl has not run"):
        partial_table(tmp_path, "kitchen", ["wgcsl"])


def test_a_camera_comparison_method_that_has_not_run_is_named(tmp_path):
    (tmp_path / "conf").symlink_to(PROJECT_ROOT / "conf")
    with pytest.raises(FileNotFoundError, match="compare_visual_method@kitchen_visual-bet has not run"):
        partial_table(tmp_path, "kitchen_visual", ["bet"], "compare_visual")
