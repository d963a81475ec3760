"""Rewrite the `src/` deps of every stage in dvc.yaml from what the stage's Kedro pipeline
imports: `python scripts/dvc_deps.py`. `tests/test_dvc_deps.py` checks dvc.yaml against the
same closure, so a stage that misses a file it runs fails the suite.

A package's folder is listed when a stage imports any of it, except `pipelines/` (per stage)
and `datasets/` (per module), where the stages import only their own part. Left out on
purpose: the Kedro wiring every run loads (settings, hooks, the pipeline registry), which
decides how a run is tracked, not what it writes."""

from __future__ import annotations

import importlib.util
import re
from pathlib import Path

import grimp
import yaml
from kedro.config import OmegaConfigLoader
from kedro.io import CatalogConfigResolver

from cbet_pipeline.pipeline_registry import register_pipelines

ROOT = Path(__file__).resolve().parents[1]
WIRING = {"cbet_pipeline.settings", "cbet_pipeline.hooks", "cbet_pipeline.pipeline_registry"}
EXAMPLE = {"dataset": "blockpush", "method": "cbet"}  # the matrix values the check substitutes


IMPORT_ENVS = ("import_bet", "import_minari", "import_lerobot")  # an ingest may read any of their sources


def stages() -> list[tuple[str, dict]]:
    """Each stage with one matrix (or `foreach: ${sources}`) item substituted."""
    dvc = yaml.safe_load((ROOT / "dvc.yaml").read_text())
    source = next(v["sources"] for v in dvc["vars"] if "sources" in v)[EXAMPLE["dataset"]]
    out = []
    for name, stage in dvc["stages"].items():
        text = yaml.safe_dump(stage.get("do", stage))
        for key, value in {**EXAMPLE, **source}.items():
            text = text.replace(f"${{item.{key}}}", value)
        out.append((name, yaml.safe_load(text.replace("${key}", EXAMPLE["dataset"]))))
    return out


def dataset_types(config: dict) -> list[str]:
    """The dataset classes of one catalog entry (an artifact wrapper and what it wraps)."""
    types = [config["type"]]
    if isinstance(config.get("dataset"), dict):
        types += dataset_types(config["dataset"])
    return types


def stage_modules():
    """A function from a registered pipeline's name to the project modules it runs."""
    graph = grimp.build_graph("cbet_pipeline")
    pipelines = register_pipelines()
    catalogs = [CatalogConfigResolver(OmegaConfigLoader(str(ROOT / "conf"), base_env="base",
                                                        default_run_env="local", env=env)["catalog"])
                for env in (None, *IMPORT_ENVS)]  # fmt: skip

    def modules_of(pipeline_name: str) -> set[str]:
        pipeline = pipelines[pipeline_name]
        roots = {node.func.__module__ for node in pipeline.nodes}
        for name in pipeline.datasets():
            if name.startswith("params:") or name == "parameters":
                continue
            for catalog in catalogs:
                for cls in dataset_types(catalog.resolve_pattern(name)):
                    module = cls.rsplit(".", 1)[0]
                    if module.startswith("cbet_pipeline"):
                        roots.add(module)
        found = set()
        for root in roots:
            found |= {root} | graph.find_upstream_modules(root)
        packages = {".".join(m.split(".")[:i]) for m in found for i in range(1, m.count(".") + 1)}
        return (found | packages) - WIRING  # a package's __init__ runs before any of its modules

    return modules_of


def file_of(module: str) -> Path:
    return Path(importlib.util.find_spec(module).origin).resolve().relative_to(ROOT)


def stage_deps(files: list[Path]) -> list[str]:
    deps = set()
    for f in files:
        parts = f.parts  # src, cbet_pipeline, <package>, ...
        if len(parts) > 4 and parts[2] == "pipelines":
            deps.add("/".join(parts[:4]))
        elif len(parts) > 3 and parts[2] not in ("pipelines", "datasets"):
            deps.add("/".join(parts[:3]))
        else:
            deps.add(f.as_posix())
    return sorted(deps, key=lambda d: (d.endswith(".py"), d))


def main() -> int:
    modules_of = stage_modules()
    path = ROOT / "dvc.yaml"
    text = path.read_text()
    for name, stage in stages():
        pipeline = stage["cmd"].split("--pipelines ")[1].split()[0]
        deps = stage_deps(sorted({file_of(m) for m in modules_of(pipeline)}))
        block = re.search(rf"^  {name}:[^\n]*\n(.*?)(?=^  \S|^  #|\Z)", text, re.S | re.M).group(0)
        lines, out, written = block.split("\n"), [], False
        for line in lines:
            if line.lstrip().startswith("- src/cbet_pipeline"):
                if not written:
                    indent = line[: len(line) - len(line.lstrip())]
                    out += [f"{indent}- {d}" for d in deps]
                    written = True
                continue
            out.append(line)
        text = text.replace(block, "\n".join(out))
        print(f"{name}: {len(deps)} code deps")
    path.write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
