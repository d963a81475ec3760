"""`dvc push` and `dvc pull` through the project's default remote, the way a second machine
gets results: the session's tiny project (every block-push stage run with `dvc repro`), copied,
its dvc.lock committed and pushed, and a `git clone` elsewhere gets every output back with
`dvc pull`, to the byte, with nothing left to reproduce."""

import json
from pathlib import Path

import pytest
import yaml

from tests.integration.project import BLOCKPUSH_STAGES, GIT, copy_project, run_in

pytestmark = pytest.mark.integration


def _files(root: Path, outs: list[str]) -> dict[str, bytes]:
    """Every file of the given outs (files or folders), by path from root."""
    found = {}
    for out in outs:
        path = root / out
        for f in [path] if path.is_file() else sorted(p for p in path.rglob("*") if p.is_file()):
            found[f.relative_to(root).as_posix()] = f.read_bytes()
    return found


def _status(root: Path) -> dict:
    return json.loads(run_in(["dvc", "status", "--json", "--with-deps", *BLOCKPUSH_STAGES], root).stdout)


def test_a_git_clone_gets_the_outputs_back_with_dvc_pull(tiny_project: Path, tmp_path):
    root = tmp_path / "first" / "cbet-pipeline"
    copy_project(tiny_project, root)  # its git history, DVC cache and outputs
    run_in([*GIT, "add", "-A"], root)  # dvc.lock (the outs themselves are git-ignored)
    run_in([*GIT, "commit", "-qm", "repro"], root)
    run_in(["dvc", "push"], root)

    # the committed default remote is a folder beside the repository, not inside it
    remote = root.parent / "cbet-pipeline-dvc-remote"
    assert (remote / "files/md5").is_dir()

    lock = yaml.safe_load((root / "dvc.lock").read_text())["stages"]
    assert {"collect@blockpush", "ingest@blockpush", "train@blockpush", "encode@blockpush",
            "compare_summary@blockpush"} <= set(lock)  # fmt: skip
    outs = [o["path"] for stage in lock.values() for o in stage["outs"]]
    assert {"data/08_reporting/blockpush/collect_metrics.json", "data/08_reporting/blockpush/ingest_metrics.json",
            "data/08_reporting/blockpush/play_data.png"} <= set(outs)  # fmt: skip
    original = _files(root, outs)
    assert (root / "mlflow.db").is_file()  # each kedro run logs there
    assert _status(root) == {}

    clone = tmp_path / "second" / "cbet-pipeline"
    clone.parent.mkdir()
    run_in(["git", "clone", "-q", str(root), str(clone)], tmp_path)
    assert not (clone / "data/01_raw/blockpush").exists()
    # elsewhere the relative default would miss the remote: point this clone at it, uncommitted
    run_in(["dvc", "remote", "modify", "--local", "default", "url", str(remote)], clone)
    # what the README says: the stages one ran, with the stages before them. A bare `dvc pull`
    # restores the same files, then exits 1 over the stages dvc.lock does not have yet (measured)
    run_in(["dvc", "pull", "--with-deps", *BLOCKPUSH_STAGES], clone)
    assert _status(clone) == {}  # nothing to reproduce: no stage runs again
    assert not (clone / "mlflow.db").exists()  # and none ran
    pulled = _files(clone, outs)
    assert sorted(pulled) == sorted(original)
    assert all(pulled[path] == data for path, data in original.items())
