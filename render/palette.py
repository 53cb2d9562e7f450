"""GIF palettes: one palette of at most 256 colours for a whole animation, chosen by a variance-based
median cut of the colour histogram of its frames, and every pixel mapped to the nearest palette colour.

- histogram: every STRIDE-th pixel of all the frames (odd, so that both column parities and every
  phase of the 4 x 4 dither are sampled), counted per 24-bit colour in one parallel pass, in a table of 2^24
  int32 (64 MB of address space; pages no colour falls in are never touched).
- palette: render.median_cut of the histogram's colours, weighted by their counts, into COLORS boxes.
- mapping: each pixel to the palette colour nearest in squared RGB distance (ties to the lower
  index), searched among the candidates of its cell of a GRID^3 grid (the colours whose distance to
  the cell's nearest point is at most the least distance any colour has to the cell's farthest
  point, so the search is exact) once per distinct colour, cached in the table.
- a frame of at most 256 distinct colours (the map pass counts them) keeps them exactly, as a
  palette of its own (a dark start, a small frame), where a palette per frame would be exact.

Counts are integers and every float sum runs in one order, so the same frames give the same palette
and the same indices. Measured on the presets (fx bench encode): at least as close to the true
colours as Pillow's per-frame median cut (PSNR 1 to 20 dB higher) at a tenth of its time.
"""

import math

import numpy as np
import taichi as ti

from fx import runtime
from fx.memory import small_pages
from render import median_cut

COLORS = 256  # a GIF palette's most
KEYS = 1 << 24  # one table slot per 24-bit colour
STRIDE = 7  # histogram sample: every STRIDE-th pixel (measured: PSNR within 0.05 dB from 3 to 9)
GRID = 16  # cells per axis of the nearest-colour search grid
CELL = 256 // GRID


@ti.func
def _key(px: ti.template(), p):
    """The 24-bit colour 0xRRGGBB of pixel p of a flat u8 RGB array."""
    return (ti.cast(px[3 * p], ti.i32) << 16) | (ti.cast(px[3 * p + 1], ti.i32) << 8) | ti.cast(px[3 * p + 2], ti.i32)


@ti.kernel
def _count(
    px: ti.types.ndarray(dtype=ti.u8, ndim=1),
    table: ti.types.ndarray(dtype=ti.i32, ndim=1),
    keys: ti.types.ndarray(dtype=ti.i32, ndim=1),
    found: ti.types.ndarray(dtype=ti.i32, ndim=1),
    stride: ti.i32,
):
    """table[colour] += 1 for every stride-th pixel; each colour's first count appends it to keys."""
    for q in range(px.shape[0] // (3 * stride)):
        k = _key(px, q * stride)
        if ti.atomic_add(table[k], 1) == 0:
            keys[ti.atomic_add(found[0], 1)] = k


def sample_stride(pixels: int) -> int:
    """STRIDE, or the least odd stride above it that keeps every count below 2^31 (1 for fewer than
    STRIDE pixels)."""
    stride = STRIDE if pixels >= STRIDE else 1
    while pixels // stride >= 2**31 - 1:
        stride += 2
    return stride


def zeroed_table(dtype=np.int32) -> np.ndarray:
    """KEYS zeros on small pages (fx.memory.small_pages), which the OS maps as they are first touched:
    the colours' scattered counts touch a few thousand of them. Measured here, a fresh process's
    palette of 120 fireworks frames: 0.23-0.24 s so, 0.30-0.34 s on NumPy's huge pages."""
    return small_pages(KEYS, dtype)


def histogram(px: np.ndarray, table: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(colours 0xRRGGBB in increasing order, their sample counts) of the flat u8 RGB pixels px,
    counted into table (all zero before and after)."""
    stride = sample_stride(px.size // 3)
    keys = np.empty(max(1, min(px.size // (3 * stride), KEYS)), np.int32)
    found = np.zeros(1, np.int32)
    _count(px, table, keys, found, stride)
    keys = np.sort(keys[: found[0]])  # the order of first counts is the threads'; sorted, it is not
    weights = table[keys].astype(np.int64)
    table[keys] = 0
    return keys, weights


# ------------------------------------------------------------------ nearest colours


def search_grid(palette: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(starts, candidates): grid cell c's candidates (module docstring) are candidates[starts[c]:
    starts[c + 1]], in increasing order: the colours whose least squared distance to the cell is at
    most the least greatest squared distance any colour has to it. In numpy, exact integers: one
    kernel less to compile and load in every process, for a few ms of work."""
    colors = np.ascontiguousarray(palette, np.int32).T[:, None, :]  # (axis, 1, colour)
    low = (np.arange(GRID, dtype=np.int32) * CELL)[None, :, None]  # each slab's least level
    high = low + CELL - 1
    near = np.maximum(np.maximum(low - colors, colors - high), 0) ** 2  # (axis, slab, colour)
    far = np.maximum(np.abs(colors - low), np.abs(colors - high)) ** 2

    def per_cell(d):
        """(GRID^3, colours): d summed over the axes for each cell (cell = (r slab, g slab, b slab))."""
        return (d[0][:, None, None] + d[1][None, :, None] + d[2][None, None, :]).reshape(GRID**3, -1)

    bound = per_cell(far).min(axis=1)
    inside = per_cell(near) <= bound[:, None]
    starts = np.zeros(GRID**3 + 1, np.int32)
    np.cumsum(inside.sum(axis=1), out=starts[1:])
    return starts, np.nonzero(inside)[1].astype(np.int32)


@ti.func
def _nearest(key, palette: ti.template(), starts: ti.template(), candidates: ti.template()):
    """The index of the palette colour nearest to colour key (ties: the lower index)."""
    r, g, b = (key >> 16) & 255, (key >> 8) & 255, key & 255
    cell = ((r // CELL) * GRID + g // CELL) * GRID + b // CELL
    best, best_d = 0, 1 << 30
    for k in range(starts[cell], starts[cell + 1]):
        c = candidates[k]
        dr, dg, db = r - palette[c, 0], g - palette[c, 1], b - palette[c, 2]
        d = dr * dr + dg * dg + db * db
        if d < best_d:
            best, best_d = c, d
    return best


INDEX_BITS = 9  # a table slot holds (stamp << INDEX_BITS) | (palette index + 1); stamp: the frame + 1


@ti.kernel
def _map_frame(
    px: ti.types.ndarray(dtype=ti.u8, ndim=1),
    table: ti.types.ndarray(dtype=ti.i32, ndim=1),
    palette: ti.types.ndarray(dtype=ti.i32, ndim=2),
    starts: ti.types.ndarray(dtype=ti.i32, ndim=1),
    candidates: ti.types.ndarray(dtype=ti.i32, ndim=1),
    stamp: ti.i32,
    out: ti.types.ndarray(dtype=ti.u8, ndim=1),
    seen: ti.types.ndarray(dtype=ti.i32, ndim=1),
    keys: ti.types.ndarray(dtype=ti.i32, ndim=1),
):
    """One frame (stamp = its number + 1, frames in order): out[p] = the nearest palette index of
    pixel p, found once per colour and kept in the table; seen[0] counts the frame's distinct colours
    up to COLORS + 1 (a counter all threads share, so no further) and keys lists them (atomic_max:
    of the threads that meet a colour in this frame, exactly one sees an older stamp)."""
    mask = (1 << INDEX_BITS) - 1
    for p in range(out.shape[0]):
        key = _key(px, p)
        v = table[key]
        if v >> INDEX_BITS != stamp:
            index = v & mask
            if index == 0:
                index = _nearest(key, palette, starts, candidates) + 1
            v = (stamp << INDEX_BITS) | index
            if ti.atomic_max(table[key], v) >> INDEX_BITS != stamp and seen[0] <= COLORS:
                slot = ti.atomic_add(seen[0], 1)  # past COLORS + 1 there is no more to know
                if slot < keys.shape[0]:
                    keys[slot] = key
        out[p] = ti.cast((v & mask) - 1, ti.u8)


def _map_exact(frame: np.ndarray, own: np.ndarray, out: np.ndarray) -> None:
    """out = each pixel's index in own, the frame's colours 0xRRGGBB in increasing order (numpy: a
    few frames of an animation need it, not worth a kernel to compile and load in every process)."""
    c = frame.reshape(-1, 3).astype(np.int32)
    out[:] = np.searchsorted(own, (c[:, 0] << 16) | (c[:, 1] << 8) | c[:, 2])


def colors_of(keys: np.ndarray) -> np.ndarray:
    """(n, 3) u8 colours of 24-bit keys 0xRRGGBB."""
    return np.stack([(keys >> 16) & 255, (keys >> 8) & 255, keys & 255], axis=1).astype(np.uint8)


# ------------------------------------------------------------------ the whole


def paletted(frames) -> tuple[np.ndarray, object]:
    """(the animation's shared palette, an iterator of each frame's ((H, W) u8 indices, (k, 3) u8
    palette, k <= COLORS)) for (n, H, W, 3) u8 frames, a frame's indices made as the iterator reaches
    it, in new memory. A frame of at most COLORS distinct colours has them as its own palette,
    exactly; every other frame's palette is the shared one, the same object (module docstring)."""
    runtime.ensure_init()
    frames = np.ascontiguousarray(frames, dtype=np.uint8)
    if len(frames) >= 1 << (31 - INDEX_BITS):
        raise ValueError(f"{len(frames)} frames is too many for one GIF palette pass")
    table = zeroed_table()
    keys, weights = histogram(frames.reshape(-1), table)
    shared = median_cut.palette(colors_of(keys), weights, COLORS)
    return shared, _mapped(frames, table, shared)


def _mapped(frames: np.ndarray, table: np.ndarray, shared: np.ndarray):
    """Each frame's (indices, palette), in order (the table's stamps need the frames in order)."""
    starts, candidates = search_grid(shared)
    levels, found = shared.astype(np.int32), np.empty(COLORS + 1, np.int32)
    for f in range(len(frames)):
        index, seen = np.empty(frames.shape[1:3], np.uint8), np.zeros(1, np.int32)
        out = index.reshape(-1)
        _map_frame(frames[f].reshape(-1), table, levels, starts, candidates, f + 1, out, seen, found)
        if seen[0] <= COLORS:  # its own colours, exactly
            own = np.sort(found[: seen[0]])
            _map_exact(frames[f], own, out)
            yield index, colors_of(own)
        else:
            yield index, shared


def quantize(frames) -> tuple[np.ndarray, list]:
    """Palettes and palette indices for (n, H, W, 3) u8 frames, all at once: ((n, H, W) u8 indices,
    n (k, 3) u8 palettes), as paletted makes them."""
    frames = np.ascontiguousarray(frames, dtype=np.uint8)
    indices, palettes = np.empty(frames.shape[:3], np.uint8), []
    for f, (index, colors) in enumerate(paletted(frames)[1]):
        indices[f] = index
        palettes.append(colors)
    return indices, palettes


def rgb(indices: np.ndarray, palettes: list) -> np.ndarray:
    """The (n, H, W, 3) u8 frames that indices and palettes (from quantize) stand for."""
    return np.stack([colors[index] for index, colors in zip(indices, palettes)])


def psnr(reference, approximation) -> float:
    """Peak signal-to-noise ratio in dB of u8 images: 10 log10(255^2 / MSE), MSE the mean squared
    difference over every pixel and channel (inf when they are equal)."""
    diff = np.asarray(reference, np.float64) - np.asarray(approximation, np.float64)
    mse = float(np.mean(diff * diff))
    return math.inf if mse == 0 else 10.0 * math.log10(255.0**2 / mse)
