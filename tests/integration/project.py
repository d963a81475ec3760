"""The tiny project the integration tests share: a fresh copy of the project's files, and
commands run in it the way a user runs them (with the tiny Kedro environment)."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

from tests.conftest import PROJECT_ROOT, project_files

# Every block-push stage (the kitchen's and the fork's tiny chains run in test_second_dataset.py):
# what a bare `dvc repro` runs for one dataset.
BLOCKPUSH_STAGES = ["evaluate@blockpush", "evaluate_visual@blockpush", "compare_summary@blockpush"]
GIT = ["git", "-c", "user.name=t", "-c", "user.email=t@t"]


def run_in(cmd: list[str], cwd: Path, check: bool = True) -> subprocess.CompletedProcess:
    """`cmd` in `cwd` with the tiny configuration; a failure shows the ends of its output."""
    env = {**os.environ, "KEDRO_ENV": "tiny", "KEDRO_DISABLE_TELEMETRY": "true", "MUJOCO_GL": "egl", "COLUMNS": "250"}
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True, timeout=600)
    if check and proc.returncode != 0:
        raise AssertionError(f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stdout[-3000:]}\n{proc.stderr[-5000:]}")
    return proc


def fresh_copy(root: Path, git: bool = True) -> Path:
    """The project's files in `root` as a clone has them: no data and no lock from another run;
    with `git`, committed as a new repository."""
    for rel in project_files():
        if rel.startswith("data/") or rel == "dvc.lock":
            continue
        dst = root / rel
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(PROJECT_ROOT / rel, dst)
    if git:
        run_in(["git", "init", "-q"], root)
        run_in([*GIT, "add", "-A"], root)
        run_in([*GIT, "commit", "-qm", "clone"], root)
    return root
