"""One tiny project for the integration modules: `dvc repro` of every block-push stage runs
once per session (about 5 minutes of the suite), and each module reads it or copies it."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.integration.project import BLOCKPUSH_STAGES, fresh_copy, run_in


@pytest.fixture(scope="session")
def tiny_project(tmp_path_factory) -> Path:
    """A fresh copy of the project as a new git repository, with `dvc repro` already run.
    test_pipelines.py changes it and puts it back test by test; others take a copy."""
    root = fresh_copy(tmp_path_factory.mktemp("clone") / "cbet-pipeline")
    run_in(["dvc", "repro", *BLOCKPUSH_STAGES], root)
    return root
