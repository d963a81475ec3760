import contextlib
import os
import shutil
import tempfile

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("KEDRO_DISABLE_TELEMETRY", "true")

from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from cbet_pipeline.recording import CameraSpec, EpisodeWriter  # noqa: E402
from tests.integration.project import (  # noqa: E402
    PROJECT_ROOT,
    TINY_PROJECT_DIR,
    project_files,
    tiny_project_build,
)

__all__ = ["PROJECT_ROOT", "project_files"]  # imported from here by the test modules


def _needs_tiny_project(item: pytest.Item) -> bool:
    return "tiny_project" in getattr(item, "fixturenames", ())


def _controls_the_run(config: pytest.Config) -> bool:
    return not hasattr(config, "workerinput")  # not an xdist worker: the run's own process


def pytest_configure(config: pytest.Config) -> None:
    """The run's folder for the tiny project, chosen before xdist starts its workers (they
    inherit it from the environment)."""
    if _controls_the_run(config):
        os.environ[TINY_PROJECT_DIR] = tempfile.mkdtemp(prefix="cbet-tiny-project-")


def pytest_unconfigure(config: pytest.Config) -> None:
    """When the run ends: a build still running is stopped, and the folder removed."""
    if _controls_the_run(config) and TINY_PROJECT_DIR in os.environ:
        tiny_project_build().stop()
        shutil.rmtree(os.environ.pop(TINY_PROJECT_DIR), ignore_errors=True)


# tests that share something beyond one test: package- or module-scoped fixtures, or the bad-input
# matrix whose summary counts every case of the module; one xdist worker runs each group, in file
# order, so those fixtures are built once and the summary sees its cases (`--dist loadgroup`)
FIXTURE_GROUPS = {"tests/pipelines/": "pipelines", "tests/integration/test_mlflow_server.py": "mlflow_server",
                  "tests/data/test_bad_input.py": "bad_input_matrix"}  # fmt: skip


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The tests on the shared tiny project last, so that it builds while the others run."""
    for item in items:
        for prefix, group in FIXTURE_GROUPS.items():
            if item.nodeid.startswith(prefix):
                item.add_marker(pytest.mark.xdist_group(group))
    items.sort(key=_needs_tiny_project)  # stable: file order within each part


@pytest.fixture(scope="session", autouse=True)
def _tiny_project_build(request: pytest.FixtureRequest) -> None:
    """Starts the tiny project's build (tests/integration/conftest.py) with the run's first test
    when any collected test needs it; under xdist the first worker starts it, once."""
    if any(_needs_tiny_project(item) for item in request.session.items):
        tiny_project_build().start()


@contextlib.contextmanager
def mlflow_tracking_uri(uri: str):
    """This process's MLflow pointed at `uri`, then put back exactly as it was: an explicit URI,
    or none, so MLFLOW_TRACKING_URI decides again. (Restoring with
    set_tracking_uri(get_tracking_uri()) pins the resolved default, and a later test's
    MLFLOW_TRACKING_URI is then ignored in this process.)"""
    import mlflow
    from mlflow.tracking._tracking_service import utils as tracking_utils

    previous, previous_env = tracking_utils._tracking_uri, os.environ.get("MLFLOW_TRACKING_URI")
    mlflow.set_tracking_uri(uri)
    try:
        yield
    finally:
        mlflow.set_tracking_uri(previous)  # None unsets MLFLOW_TRACKING_URI too
        if previous_env is None:
            os.environ.pop("MLFLOW_TRACKING_URI", None)
        else:
            os.environ["MLFLOW_TRACKING_URI"] = previous_env


def files_under(folder: Path) -> dict[str, bytes]:
    """Every file under `folder` (a steps table is a folder of shards) and its bytes."""
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def damaged_copy(recording: Path, into: Path, episode: str, damage) -> Path:
    """A copy of a recorded dataset with `damage(streams)` applied to one episode's streams.npz."""
    shutil.copytree(recording, into)
    victim = into / episode / "streams.npz"
    with np.load(victim) as z:
        streams = {k: z[k] for k in z.files}
    damage(streams)
    victim.unlink()
    np.savez(victim, **streams)
    return into


def write_synthetic_episode(
    root: Path, name: str = "episode_000000", steps: int = 12, cameras=("overhead", "front"), seed: int = 0
) -> Path:
    """An episode with random (but exactly known) streams and frames."""
    rng = np.random.default_rng(seed)
    specs = [CameraSpec(c, 32, 24) for c in cameras]
    with EpisodeWriter(
        root / name,
        env_id="test/Env-v0",
        fps=10,
        seed=seed,
        cameras=specs,
        source="test",
        extra={"mode": seed % 4, "mode_name": f"mode{seed % 4}"},
    ) as writer:
        for t in range(steps):
            frames = {c: rng.integers(0, 256, (24, 32, 3), dtype=np.uint8) for c in cameras}
            writer.add_step(t * 0.1, rng.normal(size=16), rng.normal(size=2) * 0.01, frames)
    return root / name


@pytest.fixture(scope="session")
def synthetic_dataset_template(tmp_path_factory) -> Path:
    """Four tiny episodes (8 to 11 steps, cameras overhead and front), written once per session.
    Read only: tests that change a dataset take a copy (`synthetic_dataset`)."""
    root = tmp_path_factory.mktemp("synthetic") / "raw"
    for i in range(4):
        write_synthetic_episode(root, f"episode_{i:06d}", steps=8 + i, seed=i)
    return root


@pytest.fixture
def synthetic_dataset(tmp_path: Path, synthetic_dataset_template: Path) -> Path:
    """A private copy of the synthetic dataset, free to damage."""
    root = tmp_path / "raw"
    shutil.copytree(synthetic_dataset_template, root, symlinks=True)
    return root
