"""Rewrite the `src/` deps of every stage in dvc.yaml from what the stage's Kedro pipeline
imports (the check `tests/test_dvc_deps.py` makes): `python scripts/dvc_deps.py`.

A package's folder is listed when a stage imports any of it, except `pipelines/` (per stage)
and `datasets/` (per module), where the stages import only their own part."""

from __future__ import annotations

import re
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tests.test_dvc_deps import _file_of, _stages, stage_modules  # noqa: E402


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
    for name, stage in _stages():
        pipeline = stage["cmd"].split("--pipelines ")[1].split()[0]
        deps = stage_deps(sorted({_file_of(m) for m in modules_of(pipeline)}))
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
