"""How every benchmark here reads the clock.

Taichi kernels run asynchronously, so a timed run calls ti.sync() before both clock reads; the first
call of anything pays its JIT compilation, so the timed runs follow one untimed call.
"""

import time

import taichi as ti


def clock(fn, calls: int = 1, sync: bool = True) -> float:
    """Seconds per call over one run of `calls` calls of fn, synchronised at both ends when `sync`."""
    if sync:
        ti.sync()
    start = time.perf_counter()
    for _ in range(calls):
        fn()
    if sync:
        ti.sync()
    return (time.perf_counter() - start) / calls


def timed(fn, repeats: int, sync: bool = True) -> list[float]:
    """Seconds of each of `repeats` calls of fn, after one untimed call (the JIT compilation)."""
    fn()
    return [clock(fn, 1, sync) for _ in range(repeats)]


def interleaved(variants: dict, repeats: int) -> dict[str, list[float]]:
    """Seconds per call for each variant, one value per repeat.

    variants: name -> (function, calls per run, needs ti.sync). The variants take turns within each
    repeat, so a burst of load from other processes hits them alike, in an order rotated every
    repeat, because whichever runs right after a memory-heavy variant (NumPy) is slowed by its
    lingering memory traffic. Each run starts with one untimed call, so no variant pays for the
    caches another emptied (and the first of all pays the JIT compilation there).
    """
    samples = {name: [] for name in variants}
    names = list(variants)
    for repeat in range(repeats):
        shift = repeat % len(names)
        for name in names[shift:] + names[:shift]:
            fn, calls, sync = variants[name]
            fn()
            samples[name].append(clock(fn, calls, sync))
    return samples
