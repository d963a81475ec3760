"""The import-layer contract of pyproject.toml (`make lint`) holds, and would catch an upward import."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

from tests.conftest import PROJECT_ROOT

LINT_IMPORTS = Path(sys.executable).with_name("lint-imports")


def _lint(root: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(root / "src")}
    return subprocess.run([str(LINT_IMPORTS), "--no-cache"], cwd=root, env=env, capture_output=True, text=True,
                          timeout=120)  # fmt: skip


def test_an_import_from_a_lower_layer_upwards_breaks_the_contract(tmp_path):
    """A copy of the tree passes; the same copy with `models/training.py` importing `policy.py`
    from inside a function (the inversion this contract was written against) fails, naming it."""
    shutil.copytree(PROJECT_ROOT / "src/cbet_pipeline", tmp_path / "src/cbet_pipeline",
                    ignore=shutil.ignore_patterns("__pycache__"))  # fmt: skip
    shutil.copy(PROJECT_ROOT / "pyproject.toml", tmp_path)
    clean = _lint(tmp_path)
    assert clean.returncode == 0, clean.stdout + clean.stderr
    training = tmp_path / "src/cbet_pipeline/models/training.py"
    training.write_text(training.read_text() + "\n\ndef _policy_class():\n"
                        "    from cbet_pipeline.policy import Policy\n\n    return Policy\n")  # fmt: skip
    broken = _lint(tmp_path)
    assert broken.returncode != 0
    assert "cbet_pipeline.models.training -> cbet_pipeline.policy" in broken.stdout
