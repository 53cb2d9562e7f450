"""Memory estimates, checked before allocating, so a request that cannot fit is refused up front
with the estimate instead of swapping or being killed half-way; and large host buffers on small pages
(small_pages).

available() reads the kernel's MemAvailable (Linux), else free pages (other POSIX), else None
(no check). reserve() keeps a running total of what this process has asked for (Taichi fields
are not freed before the runtime ends), so several pools together are judged too.
"""

import mmap
import os

import numpy as np

from fx.errors import CapacityError

_reserved = 0


def available():
    """Bytes of memory available to new allocations now, or None if unknown."""
    try:
        with open("/proc/meminfo") as meminfo:
            for line in meminfo:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):
        return None


def describe(nbytes: float) -> str:
    for unit, size in (("TB", 1e12), ("GB", 1e9), ("MB", 1e6)):
        if nbytes >= size:
            return f"{nbytes / size:.3g} {unit}"
    return f"{nbytes / 1e3:.3g} kB"


def check(nbytes: float, what: str, hint: str) -> None:
    """CapacityError naming the estimate when `what` (nbytes more) would not fit in memory."""
    free = available()
    if free is not None and nbytes > free:
        raise CapacityError(
            f"{what} would need about {describe(nbytes)} of memory, but {describe(free)} is available; {hint}"
        )


def reserve(nbytes: float, what: str, hint: str) -> None:
    """check() this allocation together with everything reserved before, then count it."""
    global _reserved
    check(
        _reserved + nbytes,
        what if not _reserved else f"{what}, with the {describe(_reserved)} already allocated,",
        hint,
    )
    _reserved += nbytes


def small_pages(shape, dtype) -> np.ndarray:
    """A zeroed array in fresh anonymous memory on the OS's small pages, which it maps (zeroed) as
    they are first touched. NumPy asks for huge pages for large arrays, and a fresh process on this
    machine often waits for the OS to make them by compacting memory: measured, filling 70 MB took
    12 to 200 ms on huge pages, 27 to 30 ms on small ones."""
    dtype = np.dtype(dtype)
    size = max(1, int(np.prod(shape)) * dtype.itemsize)
    if hasattr(mmap, "MAP_ANONYMOUS"):
        memory = mmap.mmap(-1, size, flags=mmap.MAP_PRIVATE | mmap.MAP_ANONYMOUS)
    else:
        memory = mmap.mmap(-1, size)
    if hasattr(mmap, "MADV_NOHUGEPAGE"):  # where the OS gives huge pages unasked (transparent huge pages "always")
        memory.madvise(mmap.MADV_NOHUGEPAGE)
    return np.frombuffer(memory, dtype, count=int(np.prod(shape))).reshape(shape)
