"""Output files that are complete or absent: checks before any work, and atomic replacement.

A file is written under a temporary name in its destination folder and renamed into place
(os.replace is atomic on one file system), so an interrupted or failed write never leaves a broken
file where a good one was; the temporary is removed on any error, Ctrl-C included.
"""

import contextlib
import os
import tempfile
from pathlib import Path

from fx.errors import OutputError

OUT = Path("out")  # where fx writes when no path is given (fx render, sweep, snapshot, the studio)


def check_folder(path, create: bool = False) -> None:
    """OutputError, before any work, when `path` cannot be written: a missing or read-only folder,
    or a file where its folder should be (the callers test for a folder in its place first, with
    check_not_folder, before its extension). create: a missing folder is fine if its parent exists and
    is writable (the caller makes it when it writes, not before)."""
    path = Path(path)
    folder = path.parent
    if create and not folder.exists() and folder.parent.is_dir() and _writable(folder.parent):
        return
    if folder.exists() and not folder.is_dir():
        raise OutputError(f"output folder {str(folder)!r} is a file, not a folder; choose another -o path")
    if not folder.is_dir():
        raise OutputError(f"output folder {str(folder)!r} does not exist; create it or choose another -o path")
    if not _writable(folder):
        raise OutputError(f"output folder {str(folder)!r} is not writable; choose another -o path")


def check_not_folder(path, example: str) -> None:
    """OutputError when `path` is a folder (a file name is wanted; `example` is one to suggest)."""
    if Path(path).is_dir():
        raise OutputError(f"output {str(path)!r} is a folder; give a file name such as {str(Path(path) / example)!r}")


def _writable(folder: Path) -> bool:
    """Whether a file can be made in `folder`, by making one: the permission bits alone pass for root,
    and a file system such as /proc refuses what they allow."""
    if not os.access(folder, os.W_OK):
        return False
    try:  # unnamed where the OS allows (O_TMPFILE): no name is made, none can be left behind
        with tempfile.TemporaryFile(prefix=".fx-probe-", dir=folder):
            return True
    except OSError:  # refused, or made but not removable (an append-only folder): not a place to write
        return False


@contextlib.contextmanager
def atomic(path):
    """Yield a temporary path beside `path` (same extension); rename it into place on success."""
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.tmp-{os.getpid()}{path.suffix}")
    try:
        yield tmp
        os.replace(tmp, path)
    except OSError as error:  # the disk filled, or the folder went away, while writing: one line, not a traceback
        if isinstance(error, OutputError):
            raise
        reason = error.strerror or type(error).__name__
        raise OutputError(f"could not write {str(path)!r}: {reason}; nothing was written there") from error
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
