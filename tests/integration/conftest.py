"""One tiny project for the integration modules: `dvc repro` of every block-push stage runs
once per test run (about 5 minutes of the suite), in the background from the start of the run
(tests/conftest.py starts it), and each module reads a copy of it.

Under pytest-xdist (`make test` runs two workers) every worker finds the same build; nobody
changes the built project itself, so a copy can be taken while another test runs commands in
its own copy."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.integration.project import copy_project, tiny_project_build


@pytest.fixture(scope="session")
def tiny_project() -> Path:
    """The project as a new git repository with `dvc repro` already run. Read it or copy it
    (`copy_project`); never change it: other tests copy it at any time."""
    return tiny_project_build().wait()


@pytest.fixture
def project_copy(tiny_project: Path, tmp_path: Path) -> Path:
    """A private copy of the tiny project for a test that runs commands in it."""
    return copy_project(tiny_project, tmp_path / "cbet-pipeline")
