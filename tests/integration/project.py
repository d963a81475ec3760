"""The tiny project the integration tests share: a fresh copy of the project's files, and
commands run in it the way a user runs them (with the tiny Kedro environment)."""

from __future__ import annotations

import os
import shutil
import subprocess
import time
from pathlib import Path

from filelock import FileLock

PROJECT_ROOT = Path(__file__).resolve().parents[2]

# Every block-push stage (the kitchen's and the fork's tiny chains run in test_second_dataset.py):
# what a bare `dvc repro` runs for one dataset.
BLOCKPUSH_STAGES = ["evaluate@blockpush", "evaluate_visual@blockpush", "compare_summary@blockpush"]
GIT = ["git", "-c", "user.name=t", "-c", "user.email=t@t"]


def project_files() -> list[str]:
    """The project's files as a fresh clone has them (tracked, plus untracked ones git does not ignore)."""
    out = subprocess.run(
        ["git", "ls-files", "--cached", "--others", "--exclude-standard"],
        cwd=PROJECT_ROOT, check=True, capture_output=True, text=True,
    ).stdout.split("\n")
    return [f for f in out if f and (PROJECT_ROOT / f).is_file()]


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


def copy_project(project: Path, root: Path) -> Path:
    """A copy of a built project in `root`: its git history, DVC cache, outputs and MLflow store
    (whose artifact folders stay the original's: MLflow records them as absolute paths)."""
    shutil.copytree(project, root, symlinks=True)
    return root


class TinyProjectBuild:
    """The session's tiny project, built once per test run by `dvc repro` in a background
    process, so that the suite's other tests run while it builds (it is 5 minutes of the
    suite). Under pytest-xdist every worker sees the same `folder`; the first one to call
    `start` starts the build, and `wait` blocks until it has finished."""

    def __init__(self, folder: Path):
        self.folder = folder
        self.root = folder / "cbet-pipeline"
        self.log = folder / "build.log"
        self.status = folder / "build.status"  # the build's exit code, once it has ended

    def start(self) -> None:
        with FileLock(str(self.folder) + ".lock"):
            if self.folder.exists():
                return
            self.folder.mkdir(parents=True)
            fresh_copy(self.root)
            env = {**os.environ, "KEDRO_ENV": "tiny", "KEDRO_DISABLE_TELEMETRY": "true", "MUJOCO_GL": "egl",
                   "COLUMNS": "250"}  # fmt: skip
            script = (f"{' '.join(['dvc', 'repro', *BLOCKPUSH_STAGES])} > {self.log} 2>&1; "
                      f"echo $? > {self.status}.part && mv {self.status}.part {self.status}")  # fmt: skip
            # in this process's group: a Ctrl-C of the suite stops the build too
            subprocess.Popen(["bash", "-c", script], cwd=self.root, env=env, stdin=subprocess.DEVNULL)

    def wait(self, timeout: float = 1800.0) -> Path:
        self.start()  # a no-op once started
        deadline = time.monotonic() + timeout
        while not self.status.exists():
            if time.monotonic() > deadline:
                raise TimeoutError(f"the tiny project's dvc repro did not end in {timeout:.0f} s; see {self.log}")
            time.sleep(1.0)
        code = self.status.read_text().strip()
        if code != "0":
            raise AssertionError(f"dvc repro of the tiny project failed ({code}):\n{self.log.read_text()[-5000:]}")
        return self.root


def shared_folder(base: Path) -> Path:
    """The run's temporary folder that every xdist worker shares (`base`: a worker's basetemp)."""
    return base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base

