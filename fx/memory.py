"""Memory estimates, checked before allocating, so a request that cannot fit is refused up front
with the estimate instead of swapping or being killed half-way.

available() reads the kernel's MemAvailable (Linux), else free pages (other POSIX), else None
(no check). reserve() keeps a running total of what this process has asked for (Taichi fields
are not freed before the runtime ends), so several pools together are judged too.
"""

import os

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
