"""Ctrl-C and SIGTERM stop a run cleanly: what the user had stays, no temporary files remain.

Python turns SIGINT into KeyboardInterrupt; SIGTERM would kill the process on the spot, leaving
a half-written temporary file, so while `sigterm_raises()` is active it raises Terminated (a
BaseException, like KeyboardInterrupt, so no `except Exception` swallows it). Either one unwinds
through fx.files.atomic(), which deletes its temporary and never renames it over the old file.
The CLI exits with the shell's codes for the two signals: 130 and 143.
"""

import contextlib
import signal

EXIT_INTERRUPTED = 128 + signal.SIGINT  # 130
EXIT_TERMINATED = 128 + signal.SIGTERM  # 143


class Terminated(BaseException):
    """SIGTERM arrived."""


@contextlib.contextmanager
def sigterm_raises():
    """Within the block, SIGTERM raises Terminated in the main thread."""

    def handler(signum, frame):
        raise Terminated()

    previous = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)
