"""The tiny project the integration tests share: a fresh copy of the project's files, and
commands run in it the way a user runs them (with the tiny Kedro environment)."""

from __future__ import annotations

import contextlib
import os
import shlex
import shutil
import signal
import sqlite3
import subprocess
import time
from pathlib import Path

import psutil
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
        cwd=PROJECT_ROOT,
        check=True,
        capture_output=True,
        text=True,
    ).stdout.split("\n")
    return [f for f in out if f and (PROJECT_ROOT / f).is_file()]


def tiny_env() -> dict[str, str]:
    """This process's environment with the tiny Kedro configuration, as every command here runs."""
    return {
        **os.environ,
        "KEDRO_ENV": "tiny",
        "KEDRO_DISABLE_TELEMETRY": "true",
        "MUJOCO_GL": "egl",
        "COLUMNS": "250",
    }


def run_in(cmd: list[str], cwd: Path, check: bool = True) -> subprocess.CompletedProcess:
    """`cmd` in `cwd` with the tiny configuration; a failure shows the ends of its output."""
    proc = subprocess.run(cmd, cwd=cwd, env=tiny_env(), capture_output=True, text=True, timeout=600)
    if check and proc.returncode != 0:
        raise AssertionError(
            f"{' '.join(cmd)} failed ({proc.returncode}):\n{proc.stdout[-3000:]}\n{proc.stderr[-5000:]}"
        )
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
    """A copy of a built project in `root`: its git history, DVC cache, outputs and MLflow store,
    whose artifact locations (absolute paths) are pointed at the copy's own folders, so that
    runs in the copy never write into the original."""
    shutil.copytree(project, root, symlinks=True)
    db = root / "mlflow.db"
    if db.exists():
        old, new = str(project.resolve()), str(root.resolve())
        with contextlib.closing(sqlite3.connect(db)) as conn, conn:
            for table, column in MLFLOW_PATH_COLUMNS:
                conn.execute(f"UPDATE {table} SET {column} = replace({column}, ?, ?)", (old, new))
    return root


# where MLflow's sqlite store keeps absolute paths
MLFLOW_PATH_COLUMNS = (("experiments", "artifact_location"), ("runs", "artifact_uri"), ("model_versions", "source"),
                       ("model_versions", "storage_location"), ("logged_models", "artifact_location"))  # fmt: skip


class TinyProjectBuild:
    """The session's tiny project, built once per test run by `dvc repro` in a background
    process, so that the suite's other tests run while it builds (it is 5 minutes of the
    suite). Every xdist worker gets the same `folder` (from the controller, `TINY_PROJECT_DIR`
    in the environment); the first one to call `start` starts the build, `wait` blocks until it
    has ended, and the controller's `stop` ends a build still running when the run ends."""

    def __init__(self, folder: Path):
        self.folder = folder
        self.root = folder / "cbet-pipeline"
        self.log = folder / "build.log"
        self.pid = folder / "build.pid"
        # the build's exit code (or why it never ran), once it has ended
        self.status = folder / "build.status"

    def start(self) -> None:
        self.folder.mkdir(parents=True, exist_ok=True)
        with FileLock(str(self.folder / "build.lock")):
            if self.pid.exists() or self.status.exists():
                return
            try:
                fresh_copy(self.root)
            except BaseException as err:
                self.status.write_text(f"the fresh copy failed: {err!r}")
                raise
            status = shlex.quote(str(self.status))
            script = (f"{shlex.join(['dvc', 'repro', *BLOCKPUSH_STAGES])} > {shlex.quote(str(self.log))} 2>&1; "
                      f"echo $? > {status}.part && mv {status}.part {status}")  # fmt: skip
            # a session of its own, so that `stop` ends all of it (dvc and its kedro runs)
            proc = subprocess.Popen(["bash", "-c", script], cwd=self.root, env=tiny_env(), stdin=subprocess.DEVNULL,
                                    start_new_session=True)  # fmt: skip
            self.pid.write_text(str(proc.pid))

    def _running(self) -> bool:
        try:
            return psutil.Process(int(self.pid.read_text())).status() != psutil.STATUS_ZOMBIE
        except (psutil.NoSuchProcess, FileNotFoundError, ValueError):
            return False

    def wait(self, timeout: float = 1800.0) -> Path:
        self.start()  # a no-op once started
        deadline = time.monotonic() + timeout
        while not self.status.exists():
            if not self._running() and not self.status.exists():
                raise AssertionError(
                    f"the tiny project's build ended without an exit code (killed?); see {self.log}"
                )
            if time.monotonic() > deadline:
                raise TimeoutError(
                    f"the tiny project's dvc repro did not end in {timeout:.0f} s; see {self.log}"
                )
            time.sleep(1.0)
        code = self.status.read_text().strip()
        if code != "0":
            log = self.log.read_text()[-5000:] if self.log.exists() else ""
            raise AssertionError(f"dvc repro of the tiny project failed ({code}):\n{log}")
        return self.root

    def stop(self) -> None:
        """End a build still running (the run was interrupted or failed before it was needed)."""
        if self._running() and not self.status.exists():
            with contextlib.suppress(ProcessLookupError):
                os.killpg(int(self.pid.read_text()), signal.SIGTERM)


TINY_PROJECT_DIR = "CBET_TINY_PROJECT_DIR"  # set by the run's controlling process, inherited by its workers


def tiny_project_build() -> TinyProjectBuild:
    """This run's build (tests/conftest.py sets the folder before any worker starts)."""
    return TinyProjectBuild(Path(os.environ[TINY_PROJECT_DIR]))
