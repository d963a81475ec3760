"""Progress bars that stay readable in log files (`dvc repro` output, CI) as well as terminals."""

from __future__ import annotations

import sys

from tqdm.auto import tqdm


def progress(total: int | None = None, desc: str = "", unit: str = "it", **kwargs) -> tqdm:
    """A tqdm bar; redrawn at most every 10 s when stderr is not a terminal."""
    interactive = sys.stderr.isatty()
    return tqdm(total=total, desc=desc, unit=unit, mininterval=0.1 if interactive else 10.0, **kwargs)
