"""Output files that are complete or absent: checks before any work, and atomic replacement.

A file is written under a temporary name in its destination folder and renamed into place
(os.replace is atomic on one file system), so an interrupted or failed write never leaves a broken
file where a good one was; the temporary is removed on any error, Ctrl-C included.
"""

import contextlib
import os
from pathlib import Path

from fx.errors import OutputError


def check_folder(path, example: str, create: bool = False) -> None:
    """OutputError, before any work, when `path` cannot be written: a missing or read-only folder,
    or a folder in its place. `example` is a file name to suggest. create: a missing folder is
    fine if its parent exists and is writable (the caller makes it when it writes, not before)."""
    path = Path(path)
    folder = path.parent
    if create and not folder.exists() and folder.parent.is_dir() and os.access(folder.parent, os.W_OK):
        return
    if not folder.is_dir():
        raise OutputError(f"output folder {str(folder)!r} does not exist; create it or choose another -o path")
    if not os.access(folder, os.W_OK):
        raise OutputError(f"output folder {str(folder)!r} is not writable; choose another -o path")
    if path.is_dir():
        raise OutputError(f"output {str(path)!r} is a folder; give a file name such as {str(path / example)!r}")


@contextlib.contextmanager
def atomic(path):
    """Yield a temporary path beside `path` (same extension); rename it into place on success."""
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.tmp-{os.getpid()}{path.suffix}")
    try:
        yield tmp
        os.replace(tmp, path)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
