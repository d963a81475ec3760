"""Each DVC stage depends on every project file its Kedro pipeline runs: the modules of its
nodes and of its catalog datasets, and everything they import (the closure
`scripts/dvc_deps.py` computes and writes). A stage that missed one would not rerun when that
code changed, and `dvc repro` would serve stale results."""

from __future__ import annotations

from pathlib import Path

import pytest

from scripts.dvc_deps import file_of, stage_modules, stages


@pytest.fixture(scope="module")
def closure():
    return stage_modules()


@pytest.mark.parametrize("name,stage", stages(), ids=[name for name, _ in stages()])
def test_stage_depends_on_the_code_it_runs(name, stage, closure):
    pipeline = stage["cmd"].split("--pipelines ")[1].split()[0]
    deps = [Path(d) for d in stage["deps"]]
    missing = sorted(
        str(path) for path in map(file_of, closure(pipeline))
        if not any(path == dep or dep in path.parents for dep in deps)
    )  # fmt: skip
    assert not missing, (
        f"dvc.yaml stage {name!r} imports files it does not list in deps (python scripts/dvc_deps.py): {missing}"
    )
