"""A variance-based median cut of weighted colours (Heckbert 1982, with the variance-minimising split
of Wu 1991), the palette of render.palette.

One box holds every colour; the box whose best split lowers the total squared error most is split,
at the plane c_a = t (a one of r, g, b, t a level) that minimises SSE(left) + SSE(right), where
SSE = sum w |c|^2 - |sum w c|^2 / sum w over a box's colours c (0..255 levels) and their weights w
(pixel counts); until there are `count` boxes or none holds two colours. Each split reads the moment
histograms (per channel and level: sum w, sum w c, sum w |c|^2) of its box's colours in one pass, so
the whole costs O(colours x depth). The palette is the boxes' weighted means, rounded. It runs as one
serial kernel, in one order: the same colours and weights give the same palette.
"""

import numpy as np
import taichi as ti

from fx import runtime

LEVELS = 256  # levels per channel


@ti.func
def _moments(colors: ti.template(), weights: ti.template(), order: ti.template(), start, end, m: ti.template()):
    """m[a, v] += (sum w, sum w r, sum w g, sum w b, sum w |c|^2) over the colours order[start:end]
    whose channel a is v; returns each channel's least and greatest level among them."""
    low = ti.Vector([LEVELS, LEVELS, LEVELS])
    high = ti.Vector([-1, -1, -1])
    for i in range(start, end):
        p = order[i]
        w = ti.cast(weights[p], ti.f64)
        r, g, b = colors[p, 0], colors[p, 1], colors[p, 2]
        q = w * ti.cast(r * r + g * g + b * b, ti.f64)
        for a in ti.static(range(3)):
            v = colors[p, a]
            low[a], high[a] = ti.min(low[a], v), ti.max(high[a], v)
            # no +=: Taichi would make these atomic adds
            m[a, v, 0] = m[a, v, 0] + w
            m[a, v, 1] = m[a, v, 1] + w * r
            m[a, v, 2] = m[a, v, 2] + w * g
            m[a, v, 3] = m[a, v, 3] + w * b
            m[a, v, 4] = m[a, v, 4] + q
    return low, high


@ti.func
def _sse(s):
    """The squared error of a box about its mean from its moments s = (W, Sr, Sg, Sb, Q)."""
    return s[4] - (s[1] ** 2 + s[2] ** 2 + s[3] ** 2) / s[0]


@ti.func
def _evaluate(
    colors: ti.template(),
    weights: ti.template(),
    order: ti.template(),
    box: ti.template(),
    stats: ti.template(),
    m: ti.template(),
    k,
):
    """Box k's mean (stats[k, 1:4]), and its best split (box[k, 2:4] = axis, level: the left part
    holds the colours whose channel is at most level) and what that gains (stats[k, 0]; -1 when the
    box holds one colour). m is all zero before and after."""
    low, high = _moments(colors, weights, order, box[k, 0], box[k, 1], m)
    total = ti.Vector([0.0, 0.0, 0.0, 0.0, 0.0], ti.f64)
    for v in range(low[0], high[0] + 1):
        for j in ti.static(range(5)):
            total[j] += m[0, v, j]
    for j in ti.static(range(3)):
        stats[k, j + 1] = total[j + 1] / total[0]
    whole = _sse(total)
    best, axis, level = whole, -1, 0
    for a in range(3):
        left = ti.Vector([0.0, 0.0, 0.0, 0.0, 0.0], ti.f64)
        for v in range(low[a], high[a]):  # a cut below the greatest level leaves both sides some
            for j in ti.static(range(5)):
                left[j] += m[a, v, j]
            if left[0] > 0:
                split = _sse(left) + _sse(total - left)
                if split < best:
                    best, axis, level = split, a, v
        for v in range(low[a], high[a] + 1):
            for j in ti.static(range(5)):
                m[a, v, j] = 0.0
    box[k, 2], box[k, 3] = axis, level
    stats[k, 0] = whole - best if axis >= 0 else -1.0


@ti.func
def _split(colors: ti.template(), order: ti.template(), box: ti.template(), k, new):
    """Partition box k's colours in place by its cut: the left part stays box k, the right is box new."""
    a, t = box[k, 2], box[k, 3]
    i, j = box[k, 0], box[k, 1] - 1
    while i <= j:
        if colors[order[i], a] <= t:
            i += 1
        else:
            order[i], order[j] = order[j], order[i]
            j -= 1
    box[new, 0], box[new, 1] = i, box[k, 1]
    box[k, 1] = i


@ti.kernel
def _median_cut(
    colors: ti.types.ndarray(dtype=ti.i32, ndim=2),
    weights: ti.types.ndarray(dtype=ti.i64, ndim=1),
    order: ti.types.ndarray(dtype=ti.i32, ndim=1),
    box: ti.types.ndarray(dtype=ti.i32, ndim=2),
    stats: ti.types.ndarray(dtype=ti.f64, ndim=2),
    m: ti.types.ndarray(dtype=ti.f64, ndim=3),
) -> ti.i32:
    """The median cut (module docstring) into at most box.shape[0] boxes, serial; returns their number.
    box[k] = (start, end) of its colours in order, (axis, level) of its cut; stats[k] = (gain, mean)."""
    count = 1
    ti.loop_config(serialize=True)
    for _ in range(1):
        for i in range(colors.shape[0]):
            order[i] = i
        box[0, 0], box[0, 1] = 0, colors.shape[0]
        # the boxes to evaluate next: box 0, then the two halves of each split. One call site of
        # _evaluate in a loop, not three inlined copies: a third of the kernel to compile and load
        first, second = 0, -1
        while True:
            for e in range(2):
                k = first if e == 0 else second
                if k >= 0:
                    _evaluate(colors, weights, order, box, stats, m, k)
            if count >= box.shape[0]:
                break
            pick, gain = -1, ti.cast(0.0, ti.f64)
            for b in range(count):  # the first of equal gains: deterministic
                if stats[b, 0] > gain:
                    pick, gain = b, stats[b, 0]
            if pick < 0:
                break
            _split(colors, order, box, pick, count)
            first, second = pick, count
            count += 1
    return count


def palette(colors: np.ndarray, weights: np.ndarray, count: int) -> np.ndarray:
    """(k, 3) uint8: the rounded weighted means of the k <= count boxes of the median cut of colours
    (n, 3) in levels with their weights (module docstring)."""
    runtime.ensure_init()
    box = np.zeros((count, 4), np.int32)
    stats = np.zeros((count, 4), np.float64)
    order = np.empty(len(colors), np.int32)
    moments = np.zeros((3, LEVELS, 5), np.float64)
    boxes = _median_cut(
        np.ascontiguousarray(colors, np.int32), np.ascontiguousarray(weights, np.int64), order, box, stats, moments
    )
    return np.clip(np.round(stats[:boxes, 1:]), 0, 255).astype(np.uint8)
