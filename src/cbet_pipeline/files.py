"""Writing a folder so that readers see the old one or the complete new one, never a half."""

from __future__ import annotations

import contextlib
import os
import shutil
import uuid
from collections.abc import Iterator
from pathlib import Path


@contextlib.contextmanager
def staged_directory(directory: str | Path) -> Iterator[Path]:
    """Yield a fresh sibling folder to write into; on success it replaces `directory` with
    renames, on error it is removed and `directory` is left as it was."""
    directory = Path(directory)
    tag = uuid.uuid4().hex[:8]
    tmp = directory.with_name(f".tmp-{directory.name}-{tag}")
    tmp.mkdir(parents=True)
    try:
        yield tmp
        old = directory.with_name(f".old-{directory.name}-{tag}")
        if directory.exists():
            os.replace(directory, old)
        os.replace(tmp, directory)
        shutil.rmtree(old, ignore_errors=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
