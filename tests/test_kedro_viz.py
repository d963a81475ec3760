"""`kedro viz build` (the kedro-viz dev dependency) on a fresh copy of the project: it must load the
project's pipelines and catalog and write them out as the static site's JSON.

Names are matched by their last dotted part, so that dataset and node names may gain a namespace
prefix (`blockpush.play_tables`) without breaking the test."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from tests.integration.project import fresh_copy

pytestmark = pytest.mark.integration  # one `kedro viz build`: about 10 s on 2 cores


def _leaf(name: str) -> str:
    return name.rsplit(".", 1)[-1]


@pytest.fixture(scope="module")
def project(tmp_path_factory) -> Path:
    """A fresh copy of the project's files (as in tests/integration), without data or a DVC lock."""
    return fresh_copy(tmp_path_factory.mktemp("viz") / "cbet-pipeline", git=False)


def test_kedro_viz_build_shows_the_pipelines_and_datasets(project):
    env = {**os.environ, "KEDRO_DISABLE_TELEMETRY": "true", "MUJOCO_GL": "egl", "COLUMNS": "250"}
    cmd = [sys.executable, "-m", "kedro", "viz", "build"]
    proc = subprocess.run(
        cmd, cwd=project, env=env, capture_output=True, text=True, timeout=300, stdin=subprocess.DEVNULL
    )
    # kedro-viz 12.5 exits 0 even when the project fails to load: it only prints "ERROR: Failed to build"
    ok = (
        proc.returncode == 0
        and "Success!" in proc.stdout
        and "Failed to build" not in proc.stdout + proc.stderr
    )
    assert ok, f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stdout[-3000:]}\n{proc.stderr[-5000:]}"

    api = project / "build" / "api"
    assert (project / "build" / "index.html").is_file()
    main = json.loads((api / "main").read_text())
    ids = {p["id"] for p in main["pipelines"]}
    assert {"__default__", "train", "evaluate"} <= ids, ids
    for pipeline_id in ids:
        assert (api / "pipelines" / pipeline_id).is_file(), pipeline_id

    train = json.loads((api / "pipelines" / "train").read_text())
    assert train["selected_pipeline"] == "train"
    train_tasks = [n["name"] for n in train["nodes"] if n["type"] == "task"]
    assert any("train" in _leaf(name) for name in train_tasks), train_tasks

    default = json.loads((api / "pipelines" / "__default__").read_text())
    tasks = {n["id"]: n["name"] for n in default["nodes"] if n["type"] == "task"}
    datasets = {n["id"]: n for n in default["nodes"] if n["type"] == "data"}
    assert any(_leaf(name) == "train_cbet" for name in tasks.values()), sorted(tasks.values())
    tables = [n for n in datasets.values() if n["name"].endswith("play_tables")]
    assert tables, sorted(n["name"] for n in datasets.values())
    assert all(n["dataset_type"].endswith("PlayTablesDataset") for n in tables), tables
    # the tables feed training: an edge from a play_tables dataset into a training node
    table_ids = {n["id"] for n in tables}
    assert any(
        e["source"] in table_ids and "train" in _leaf(tasks.get(e["target"], "")) for e in default["edges"]
    ), default["edges"]
    # the picture is drawn in the data layers of the README's diagram
    assert {"raw", "intermediate", "models", "reporting"} <= set(default.get("layers", [])), default.get(
        "layers"
    )
    assert all(n.get("layer") == "intermediate" for n in tables), tables
