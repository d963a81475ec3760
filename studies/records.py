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


class RecordLines:
    """A study's JSON lines, one per run: each printed as it comes, all written to `--out` at
    the end (the lines of one invocation, unlike `report_record`'s running log)."""

    def __init__(self) -> None:
        self.lines: list[str] = []

    def add(self, record: dict) -> None:
        self.lines.append(json.dumps(record))
        print(self.lines[-1], flush=True)

    def write(self, out: str | Path | None) -> None:
        if out:
            Path(out).write_text("\n".join(self.lines) + "\n")
