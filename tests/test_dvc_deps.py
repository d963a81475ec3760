"""Each DVC stage depends on every project file its Kedro pipeline runs: the modules of its
nodes and of its catalog datasets, and everything they import. A stage that missed one would
not rerun when that code changed, and `dvc repro` would serve stale results.

Left out on purpose: the Kedro wiring every run loads (settings, hooks, the pipeline
registry), which decides how a run is tracked, not what it writes."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import grimp
import pytest
import yaml
from kedro.config import OmegaConfigLoader
from kedro.io import CatalogConfigResolver

from cbet_pipeline.pipeline_registry import register_pipelines
from tests.conftest import PROJECT_ROOT

WIRING = {"cbet_pipeline.settings", "cbet_pipeline.hooks", "cbet_pipeline.pipeline_registry"}
EXAMPLE = {"dataset": "blockpush", "method": "cbet"}  # the matrix values the check substitutes


IMPORT_ENVS = ("import_bet", "import_minari", "import_lerobot")  # an ingest may read any of their sources


def _stages() -> list[tuple[str, dict]]:
    """Each stage with one matrix (or `foreach: ${sources}`) item substituted."""
    dvc = yaml.safe_load((PROJECT_ROOT / "dvc.yaml").read_text())
    source = next(v["sources"] for v in dvc["vars"] if "sources" in v)[EXAMPLE["dataset"]]
    out = []
    for name, stage in dvc["stages"].items():
        text = yaml.safe_dump(stage.get("do", stage))
        for key, value in {**EXAMPLE, **source}.items():
            text = text.replace(f"${{item.{key}}}", value)
        out.append((name, yaml.safe_load(text.replace("${key}", EXAMPLE["dataset"]))))
    return out


def _dataset_types(config: dict) -> list[str]:
    """The dataset classes of one catalog entry (an artifact wrapper and what it wraps)."""
    types = [config["type"]]
    if isinstance(config.get("dataset"), dict):
        types += _dataset_types(config["dataset"])
    return types


def stage_modules():
    """A function from a registered pipeline's name to the project modules it runs."""
    graph = grimp.build_graph("cbet_pipeline")
    pipelines = register_pipelines()
    catalogs = [CatalogConfigResolver(OmegaConfigLoader(str(PROJECT_ROOT / "conf"), base_env="base",
                                                        default_run_env="local", env=env)["catalog"])
                for env in (None, *IMPORT_ENVS)]  # fmt: skip

    def modules_of(pipeline_name: str) -> set[str]:
        pipeline = pipelines[pipeline_name]
        roots = {node.func.__module__ for node in pipeline.nodes}
        for name in pipeline.datasets():
            if name.startswith("params:") or name == "parameters":
                continue
            for catalog in catalogs:
                for cls in _dataset_types(catalog.resolve_pattern(name)):
                    module = cls.rsplit(".", 1)[0]
                    if module.startswith("cbet_pipeline"):
                        roots.add(module)
        found = set()
        for root in roots:
            found |= {root} | graph.find_upstream_modules(root)
        packages = {".".join(m.split(".")[:i]) for m in found for i in range(1, m.count(".") + 1)}
        return (found | packages) - WIRING  # a package's __init__ runs before any of its modules

    return modules_of


@pytest.fixture(scope="module")
def closure():
    return stage_modules()


def _file_of(module: str) -> Path:
    return Path(importlib.util.find_spec(module).origin).resolve().relative_to(PROJECT_ROOT)


@pytest.mark.parametrize("name,stage", _stages(), ids=[name for name, _ in _stages()])
def test_stage_depends_on_the_code_it_runs(name, stage, closure):
    pipeline = stage["cmd"].split("--pipelines ")[1].split()[0]
    deps = [Path(d) for d in stage["deps"]]
    missing = sorted(
        str(path) for path in map(_file_of, closure(pipeline))
        if not any(path == dep or dep in path.parents for dep in deps)
    )  # fmt: skip
    assert not missing, f"dvc.yaml stage {name!r} imports files it does not list in deps (python scripts/dvc_deps.py): {missing}"
