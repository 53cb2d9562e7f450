"""gc_paused: Python's cyclic garbage collector held off around a render's frame loop and its encoding.

Neither makes reference cycles of note (their objects go by reference counting), but both allocate
enough to trigger collections, each of which walks the young objects, and now and then every
object in the process: in fx render fireworks 87 young collections in the frame loop (34 ms) and a
full one while writing the GIF (58 ms), measured. What cycles they leave are collected after.
"""

import contextlib
import gc


@contextlib.contextmanager
def gc_paused():
    """The collector disabled inside the block, and enabled after it only if it was before."""
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()
