"""Counter-based random numbers: a pure function of (seed, index, stream).

The same (seed, index, stream) gives the same number on every run, thread count and backend,
and draws for one particle or emitter never shift another's, because nothing is sequential.
Never use ti.random(): its sequence depends on launch order and thread count.

The hash is PCG-RXS-M-XS 32 (Jarzynski & Olano, "Hash Functions for GPU Rendering", JCGT 2020),
chained over the three keys; the 64-bit index is folded in as two 32-bit words. `uniform` keeps the
top 24 bits, so its values are exact in float32 and lie in [0, 1).

Each function exists twice with identical results: a @ti.func for kernels, and a vectorised
numpy version for the host (tests check that they agree bit for bit).
"""

from __future__ import annotations

import numpy as np
import taichi as ti

_MUL = 747796405
_INC = 2891336453
_MIX = 277803737
_TO_UNIT = 1.0 / 16777216.0  # 2**-24


@ti.func
def _pcg(v):
    state = v * ti.u32(_MUL) + ti.u32(_INC)
    word = ((state >> ((state >> ti.u32(28)) + ti.u32(4))) ^ state) * ti.u32(_MIX)
    return (word >> ti.u32(22)) ^ word


@ti.func
def hash_u32(seed, index, stream):
    """32 random bits for (seed, index, stream); index may be 64-bit."""
    idx = ti.cast(index, ti.i64)
    lo = ti.cast(idx & ti.i64(0xFFFFFFFF), ti.u32)
    hi = ti.cast((idx >> ti.i64(32)) & ti.i64(0xFFFFFFFF), ti.u32)
    h = _pcg(ti.cast(stream, ti.u32))
    h = _pcg(h ^ hi)
    h = _pcg(h ^ lo)
    return _pcg(h ^ ti.cast(seed, ti.u32))


@ti.func
def uniform(seed, index, stream):
    """A float in [0, 1) for (seed, index, stream)."""
    return ti.cast(hash_u32(seed, index, stream) >> ti.u32(8), float) * _TO_UNIT


def _pcg_np(v: np.ndarray) -> np.ndarray:
    state = v * np.uint32(_MUL) + np.uint32(_INC)
    word = ((state >> ((state >> np.uint32(28)) + np.uint32(4))) ^ state) * np.uint32(_MIX)
    return (word >> np.uint32(22)) ^ word


def hash_u32_np(seed, index, stream) -> np.ndarray:
    """Host twin of hash_u32, vectorised over any broadcastable arguments."""
    idx = np.asarray(index, dtype=np.int64).astype(np.uint64)  # two's complement, like ti.cast
    lo = (idx & np.uint64(0xFFFFFFFF)).astype(np.uint32)
    hi = (idx >> np.uint64(32)).astype(np.uint32)
    with np.errstate(over="ignore"):
        h = _pcg_np(np.asarray(stream, dtype=np.int64).astype(np.uint32))
        h = _pcg_np(h ^ hi)
        h = _pcg_np(h ^ lo)
        h = _pcg_np(h ^ np.asarray(seed, dtype=np.int64).astype(np.uint32))
    return np.asarray(h, dtype=np.uint32)


def uniform_np(seed, index, stream) -> np.ndarray:
    """Host twin of uniform: float64 values in [0, 1), exactly representable in float32."""
    return (hash_u32_np(seed, index, stream) >> np.uint32(8)).astype(np.float64) * _TO_UNIT


class Draws:
    """uniform_np(seed, index, stream) of one (seed, index) for many streams: the streams named
    up front are hashed together in one vectorised pass (identical values), others on first use."""

    def __init__(self, seed, index, streams=()):
        self.seed, self.index = seed, np.asarray(index, dtype=np.int64)
        streams = tuple(streams)
        rows = uniform_np(seed, self.index[None, :], np.asarray(streams, dtype=np.int64)[:, None]) if streams else ()
        self._rows = dict(zip(streams, rows))

    def __call__(self, stream: int) -> np.ndarray:
        row = self._rows.get(stream)
        if row is None:
            row = self._rows[stream] = uniform_np(self.seed, self.index, stream)
        return row
