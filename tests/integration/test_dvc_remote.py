"""`dvc push` and `dvc pull` through the project's default remote, the way a second machine
gets results: the first stages of the main job run with `dvc repro` on the tiny configuration
in a fresh copy of the project, dvc.lock is committed and pushed, and a `git clone` elsewhere
gets every output back with `dvc pull`, to the byte, with nothing left to reproduce."""

import json
import shutil
from pathlib import Path

import pytest
import yaml

from tests.conftest import PROJECT_ROOT, project_files
from tests.integration.test_pipelines import _run

pytestmark = pytest.mark.integration
# collect -> ingest, the two smallest stages (about 20 s each, most of it Kedro's start): their
# metrics and plot (collect_metrics.json, ingest_metrics.json, play_data.png) were `cache: false`
# outs before, which a pull could not restore
STAGE = "ingest@blockpush"
GIT = ["git", "-c", "user.name=t", "-c", "user.email=t@t"]


def _files(root: Path, outs: list[str]) -> dict[str, bytes]:
    """Every file of the given outs (files or folders), by path from root."""
    found = {}
    for out in outs:
        path = root / out
        for f in [path] if path.is_file() else sorted(p for p in path.rglob("*") if p.is_file()):
            found[f.relative_to(root).as_posix()] = f.read_bytes()
    return found


def _status(root: Path) -> dict:
    return json.loads(_run(["dvc", "status", "--json", "--with-deps", STAGE], root).stdout)


def test_a_git_clone_gets_the_outputs_back_with_dvc_pull(tmp_path):
    root = tmp_path / "first" / "cbet-pipeline"
    for rel in project_files():
        if rel.startswith("data/") or rel == "dvc.lock":
            continue  # as in tests/integration/test_pipelines.py: no data, no lock from another run
        (root / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(PROJECT_ROOT / rel, root / rel)
    _run(["git", "init", "-q"], root)
    _run([*GIT, "add", "-A"], root)
    _run([*GIT, "commit", "-qm", "copy"], root)
    _run(["dvc", "repro", STAGE], root)  # the tiny configuration: _run sets KEDRO_ENV=tiny
    _run([*GIT, "add", "-A"], root)  # dvc.lock (the outs themselves are git-ignored)
    _run([*GIT, "commit", "-qm", "repro"], root)
    _run(["dvc", "push"], root)

    # the committed default remote is a folder beside the repository, not inside it
    remote = root.parent / "cbet-pipeline-dvc-remote"
    assert (remote / "files/md5").is_dir()

    lock = yaml.safe_load((root / "dvc.lock").read_text())["stages"]
    assert set(lock) == {"collect@blockpush", STAGE}
    outs = [o["path"] for stage in lock.values() for o in stage["outs"]]
    assert {"data/08_reporting/blockpush/collect_metrics.json", "data/08_reporting/blockpush/ingest_metrics.json",
            "data/08_reporting/blockpush/play_data.png"} <= set(outs)  # fmt: skip
    original = _files(root, outs)
    assert (root / "mlflow.db").is_file()  # each kedro run logs there
    assert _status(root) == {}

    clone = tmp_path / "second" / "cbet-pipeline"
    clone.parent.mkdir()
    _run(["git", "clone", "-q", str(root), str(clone)], tmp_path)
    assert not (clone / "data/01_raw/blockpush").exists()
    # elsewhere the relative default would miss the remote: point this clone at it, uncommitted
    _run(["dvc", "remote", "modify", "--local", "default", "url", str(remote)], clone)
    # what the README says: the stages one ran, with the stages before them. A bare `dvc pull`
    # restores the same files, then exits 1 over the stages dvc.lock does not have yet (measured)
    _run(["dvc", "pull", "--with-deps", STAGE], clone)
    assert _status(clone) == {}  # nothing to reproduce: no stage runs again
    assert not (clone / "mlflow.db").exists()  # and none ran
    pulled = _files(clone, outs)
    assert sorted(pulled) == sorted(original)
    assert all(pulled[path] == data for path, data in original.items())
