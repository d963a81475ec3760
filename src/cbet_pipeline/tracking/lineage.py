"""What a run ran on: the code's git commit, the datasets it covers, and each input's DVC
data version (its md5 in dvc.lock while the file still matches DVC's record of it)."""

from __future__ import annotations

import hashlib
import logging
import subprocess
import warnings
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import mlflow
from dvc.exceptions import DvcException, NotDvcRepoError
from dvc.repo import Repo
from mlflow.data.dataset_source_registry import resolve_dataset_source
from mlflow.data.meta_dataset import MetaDataset

if TYPE_CHECKING:
    from kedro.pipeline import Pipeline

log = logging.getLogger(__name__)

GIT_COMMIT_TAG = "cbet.git_commit"  # the commit of the code that ran, "+dirty" with local changes
DATASET_TAG = "cbet.dataset"  # the datasets (Kedro namespaces) a run's nodes belong to
DATA_VERSION_TAG_PREFIX = (
    "cbet.data_version."  # + input name: its DVC md5 (dvc.lock), or "untracked:<digest>"
)


def git_commit_tags(directory: str | Path = ".") -> dict[str, str]:
    """{GIT_COMMIT_TAG: commit} of the git checkout at `directory` (none outside one)."""
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=directory, capture_output=True, text=True,
                                timeout=10, check=True).stdout.strip()  # fmt: skip
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=directory,
                               capture_output=True, text=True, timeout=10, check=True).stdout.strip()  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return {}
    return {GIT_COMMIT_TAG: commit + ("+dirty" if dirty else "")}


def dataset_tags(namespaces: Iterable[str | None]) -> dict[str, str]:
    """{DATASET_TAG: "blockpush"}: the datasets (first part of each node's namespace) a run
    covers, comma-separated when it covers several; none for nodes outside any dataset."""
    names = sorted({ns.split(".")[0] for ns in namespaces if ns})
    return {DATASET_TAG: ",".join(names)} if names else {}


def dvc_locked_versions(root: str | Path = ".") -> dict[str, dict]:
    """{absolute path: DVC's record of it (md5, size, nfiles)} for every stage output that the
    DVC project at `root` has recorded in its dvc.lock (none outside a project or without a lock).

    Read through DVC's own index, so lock entries of stages dvc.yaml no longer has are left
    out. Under `dvc repro` the stages upstream of the running one are recorded before it starts.
    Building the index costs about a second, paid only by runs in a project with a dvc.lock."""
    root = Path(root).resolve()
    if not (root / "dvc.lock").is_file():
        return {}
    try:  # the index needs no git: a project exported without one (`git archive`) is read too
        with Repo(str(root), config={"core": {"no_scm": True}}) as repo:
            return {
                Path(out.fs_path).resolve().as_posix(): {
                    "md5": out.hash_info.value,
                    "size": out.meta.size,
                    "nfiles": out.meta.nfiles,
                }
                for out in repo.index.outs
                if out.hash_info and out.hash_info.value
            }
    except NotDvcRepoError:
        return {}
    except DvcException as err:  # bookkeeping: a project DVC cannot read still runs, untracked
        log.warning("%s: DVC cannot read the project's stages, inputs logged as untracked: %s", root, err)
        return {}


def _files(path: Path) -> list[Path]:
    return sorted(p for p in path.rglob("*") if p.is_file()) if path.is_dir() else [path]


def _still_recorded(path: Path, record: dict) -> bool:
    """Whether DVC's record still describes `path` (its size and file count): a plain `kedro
    run` after `dvc repro` changes the data without updating dvc.lock."""
    files = _files(path)
    if record.get("size") is not None and sum(f.stat().st_size for f in files) != record["size"]:
        return False
    return record.get("nfiles") is None or len(files) == record["nfiles"]


def _fingerprint(path: Path) -> str:
    """A cheap digest of files' names, sizes and modification times (data DVC does not track)."""
    h = hashlib.md5()
    for f in _files(path):
        st = f.stat()
        h.update(
            f"{f.relative_to(path) if path.is_dir() else f.name}:{st.st_size}:{st.st_mtime_ns}\n".encode()
        )
    return h.hexdigest()


def data_version(path: str | Path, locked: dict[str, dict]) -> str:
    """The DVC md5 of `path` (or of the tracked folder holding it) while dvc.lock still
    describes it, else "untracked:<digest>"."""
    path = Path(path).resolve()
    for candidate in (path, *path.parents):
        record = locked.get(candidate.as_posix())
        if record is not None:
            if _still_recorded(candidate, record):
                return record["md5"]
            break
    return f"untracked:{_fingerprint(path)}"


def log_input_datasets(inputs: dict[str, Path], context: str, root: str | Path = ".") -> dict[str, str]:
    """Log each existing input as an MLflow dataset input (name, digest, source: the runs
    table's Dataset column) and tag the run with each one's DVC data version."""
    existing = {name: path for name, path in inputs.items() if Path(path).exists()}
    if not existing:
        return {}  # nothing to version: DVC's index is not built
    locked = dvc_locked_versions(root)
    tags = {}
    for name, path in existing.items():
        version = data_version(path, locked)
        digest = version.removeprefix("untracked:").removesuffix(".dir")[:32]
        with warnings.catch_warnings():  # MLflow registers the local file source twice and says so
            warnings.filterwarnings("ignore", message="The specified dataset source can be interpreted")
            source = resolve_dataset_source(str(Path(path).resolve()))
        mlflow.log_input(MetaDataset(source, name=name, digest=digest), context=context)
        tags[f"{DATA_VERSION_TAG_PREFIX}{name}"] = version
    if tags:
        mlflow.set_tags(tags)
    return tags


def dataset_path(catalog: Any, name: str) -> Path | None:
    """The file or folder catalog entry `name` reads, from its resolved configuration (an
    MLflow artifact wrapper's inner dataset too); None for a dataset without a path."""
    config = catalog.config_resolver.resolve_pattern(name)
    for part in (config, config.get("dataset") if isinstance(config.get("dataset"), dict) else {}):
        for key in ("filepath", "path"):
            if part.get(key):
                return Path(str(part[key]))
    return None


def data_inputs(pipeline: Pipeline, catalog: Any) -> dict[str, Path]:
    """{dataset name: path} of the files and folders a pipeline reads and does not write
    (parameters, descriptions and the paths handed to writers left out)."""
    out = {}
    for name in sorted(pipeline.inputs()):
        if name.startswith("params:") or name == "parameters" or name.endswith("dataset_description"):
            continue
        kind = catalog.get_type(name)
        if kind is None or kind.endswith("LocalPathDataset"):
            continue
        path = dataset_path(catalog, name)
        if path is not None:
            out[name] = path
    return out
