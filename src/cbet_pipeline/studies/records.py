"""Where a study's figures go: one JSON line per run, printed and appended to a log that keeps
every run, so reruns and variants sit side by side."""

from __future__ import annotations

import json
from pathlib import Path


def report_record(record: dict, out: str | Path) -> str:
    """Print `record` as one JSON line and append it to `out` (its folder made if needed)."""
    line = json.dumps(record)
    print(line)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with out.open("a") as f:
        f.write(line + "\n")
    return line
