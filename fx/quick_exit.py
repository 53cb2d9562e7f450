"""The `fx` command's quick exit: the process ends once the atexit handlers have run, without the
interpreter's teardown, which frees every module, field and compiled kernel one by one (measured:
about 0.17 s after every `fx render`'s file was written, 0.03 s without it).

fx imports this module before Taichi, so its handler is registered first and so runs last (atexit
runs its handlers last in, first out): Taichi's and every library's handlers (temporary files) have
run by then. It acts only when the `fx` command armed it (fx.cli.run, as the process's own
program); a program that imports fx, or calls fx.cli.run and goes on, exits as Python exits.
Before leaving it finalises Taichi's program, which writes the offline cache of the kernels
compiled here (else the next run compiles them again), and flushes stdout and stderr.
"""

import atexit
import os
import sys

_ARMED: dict = {}


def arm(code: int) -> None:
    """Have the process end with status `code` as soon as Python's atexit handlers have run."""
    _ARMED["code"] = int(code)


@atexit.register
def _leave() -> None:
    if "code" not in _ARMED:
        return
    from fx import runtime

    runtime.finalize()
    code = _ARMED["code"]
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe or stream: what was left for it is lost
            code = code or 1
    os._exit(code)
