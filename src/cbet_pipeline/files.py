"""Writing a file or a folder so that readers see the old one or the complete new one, never a half.

`staged_file` hands out a hidden sibling path to write one file into and renames it over
the target when the writer is done (`os.replace`, atomic on POSIX); `write_text_atomic`
is the common case.

`staged_directory` hands out a hidden sibling folder to write into and publishes it in one
step: on Linux an atomic exchange of the two folders (`renameat2(RENAME_EXCHANGE)`), so the
path always names a complete folder, old or new, even if the process is killed at any
moment. Where the exchange is unsupported it falls back to two renames, and a process
killed between them leaves the old folder under a `.old-` name that `recover_directory`
(called by the next writer and by readers) puts back.

Stage names carry the writer's pid, so a later writer removes the stages of dead writers
and leaves those of a live one (two ingests at once) alone.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import errno
import os
import shutil
import sys
import uuid
from collections.abc import Callable, Iterator
from pathlib import Path

_AT_FDCWD = -100
_RENAME_EXCHANGE = 2
_libc = None
if sys.platform.startswith("linux"):
    with contextlib.suppress(OSError):
        _libc = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)

# Called with a short name after each file-system operation of a publish; tests use it to
# stop a publish after each operation in turn.
OperationHook = Callable[[str], None]


def exchange_paths(a: str | Path, b: str | Path) -> bool:
    """Atomically swap two existing paths; False where the system cannot."""
    renameat2 = getattr(_libc, "renameat2", None)
    if renameat2 is None:
        return False
    if renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.EINVAL, errno.ENOSYS, errno.ENOTSUP, errno.EXDEV):
        return False
    raise OSError(err, os.strerror(err), str(a), None, str(b))


def new_stage(directory: str | Path) -> Path:
    """A fresh, empty hidden sibling of `directory` to build it in, for writers that cannot
    use `staged_directory` as one `with` block; `publish_directory` puts it in place."""
    directory = Path(directory)
    directory.parent.mkdir(parents=True, exist_ok=True)
    recover_directory(directory)
    stage = _stage_name("tmp", directory)
    stage.mkdir()
    return stage


def _stage_name(kind: str, directory: Path, pid: int | None = None) -> Path:
    return directory.with_name(f".{kind}-{directory.name}-{pid or os.getpid()}-{uuid.uuid4().hex[:8]}")


def _stage_pid(stage: Path, directory: Path) -> int | None:
    rest = stage.name.split(f"-{directory.name}-", 1)
    try:
        return int(rest[1].split("-")[0]) if len(rest) == 2 else None
    except ValueError:
        return None


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _stages(directory: Path, kind: str) -> list[Path]:
    if not directory.parent.is_dir():
        return []
    return sorted(directory.parent.glob(f".{kind}-{directory.name}-*"), key=lambda p: p.stat().st_mtime)


def recover_directory(directory: str | Path) -> None:
    """Undo what a killed writer left: restore the old folder if it was moved away and not
    replaced, and remove the stages of writers that are no longer running."""
    directory = Path(directory)
    for old in reversed(_stages(directory, "old")):
        pid = _stage_pid(old, directory)
        if pid is not None and pid != os.getpid() and _pid_alive(pid):
            continue
        if not directory.exists():
            with contextlib.suppress(FileNotFoundError):
                os.rename(old, directory)
                continue
        shutil.rmtree(old, ignore_errors=True)
    for tmp in _stages(directory, "tmp"):
        pid = _stage_pid(tmp, directory)
        if pid is not None and pid != os.getpid() and not _pid_alive(pid):
            shutil.rmtree(tmp, ignore_errors=True)


def publish_directory(staged: Path, directory: Path, on_operation: OperationHook | None = None) -> None:
    """Put the complete folder `staged` at `directory` (replacing what is there)."""
    step = on_operation or (lambda name: None)
    if not directory.exists():
        os.rename(staged, directory)
        step("rename")
        return
    if exchange_paths(staged, directory):
        step("exchange")
        shutil.rmtree(staged, ignore_errors=True)  # now the old folder
        step("remove-old")
        return
    old = _stage_name("old", directory)
    os.rename(directory, old)
    step("move-old-away")
    os.rename(staged, directory)
    step("rename")
    shutil.rmtree(old, ignore_errors=True)
    step("remove-old")


@contextlib.contextmanager
def staged_directory(directory: str | Path, on_operation: OperationHook | None = None) -> Iterator[Path]:
    """Yield a fresh sibling folder to write into; on success it replaces `directory`, on
    error it is removed and `directory` is left as it was."""
    directory = Path(directory)
    directory.parent.mkdir(parents=True, exist_ok=True)
    recover_directory(directory)
    tmp = _stage_name("tmp", directory)
    tmp.mkdir()
    if on_operation:
        on_operation("mkdir-stage")
    try:
        yield tmp
        publish_directory(tmp, directory, on_operation)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


@contextlib.contextmanager
def staged_file(path: str | Path) -> Iterator[Path]:
    """Yield a hidden sibling path to write one file into; on success it replaces `path`, on
    error it is removed and `path` is left as it was."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".tmp-{os.getpid()}-{uuid.uuid4().hex[:8]}-{path.name}")
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


def write_text_atomic(path: str | Path, text: str) -> Path:
    """`path.write_text(text)`, all or nothing."""
    with staged_file(path) as tmp:
        tmp.write_text(text)
    return Path(path)
