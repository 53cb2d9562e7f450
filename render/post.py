"""Post-processing: HDR buffer -> bloom -> exposure -> tone map -> exact sRGB -> dither -> u8.

- bloom (Jimenez 2014): level 0 is the 2 x 2 box filter of hdr, each pixel weighted by
  max(lum - threshold, 0) / lum (a soft knee on luminance); each of the next four levels is the
  2 x 2 box filter of the one above, at half its size. Back up, coarsest first, each level gets the
  bilinear upsample of the one below added (a tent filter, for a level twice the size), and the
  frame gets strength x the upsample of level 0; so a one-pixel spark gets both a tight glow and a
  wide halo (level 4's texels are 32 pixels across). The levels share one field; the chain and the
  encode pass are one kernel, launched once a frame; the last upsample is done by the encode pass,
  so hdr is read, never written. Upsamples onto twice the size walk rows carrying the interpolated
  columns, and every large pass is a parallel loop over pieces of rows (see Post); `fx bench
  encode` measures the bloom's share of a frame's render.
- tone maps (per channel, x after exposure): "aces" (Narkowicz 2016 fit,
  x (2.51 x + 0.03) / (x (2.43 x + 0.59) + 0.14)), "reinhard" (x / (1 + x)), "clamp" (min(x, 1)).
- sRGB (IEC 61966-2-1): 12.92 x for x <= 0.0031308, else 1.055 x^(1/2.4) - 0.055, read from a
  4097-entry table of the exact curve with linear interpolation (error < 0.005 of a u8 level;
  it halves the cost of the encode pass, which a pow per channel dominated).
- dither: a 4x4 Bayer threshold in [-0.5, 0.5) LSB before rounding, against banding in dark glows.
- u8 with the row flip: buffer row j (up) becomes image row H - 1 - j.
"""

import dataclasses

import numpy as np
import taichi as ti

from fx import runtime, validate
from fx.state import THREAD_BLOCK

TONEMAPS = ("aces", "reinhard", "clamp")
SRGB_TABLE = 4096
ACES_WHITE = 7.25  # the exposed linear value from which ACES (below) is white: 7.2417 and up map to 1
SMALL_LEVEL = 16384  # texels: bloom levels this small run on one CPU thread (see Post)
_BAYER = (0, 8, 2, 10, 12, 4, 14, 6, 3, 11, 1, 9, 15, 7, 13, 5)


@dataclasses.dataclass(frozen=True)
class Look:
    """How a frame is finished (parameters). Colours are linear RGB.

    background_top, background_bottom: the colours at the top and bottom edges of the frame's
    vertical gradient. exposure: a multiplier before the tone map, > 0. tonemap: one of TONEMAPS.
    bloom: the glow's strength (0 = off). bloom_threshold: the luminance above which light blooms.
    dither: an ordered dither of +-0.5 of a level before quantising to 8 bits (against banding).
    """

    background_top: tuple = (0.0, 0.0, 0.0)
    background_bottom: tuple = (0.0, 0.0, 0.0)
    exposure: float = 1.0
    tonemap: str = "aces"
    bloom: float = 0.0
    bloom_threshold: float = 1.0
    dither: bool = True

    def __post_init__(self):
        for name in ("background_top", "background_bottom"):
            object.__setattr__(self, name, validate.vector3(name, getattr(self, name)))
        validate.scalar("exposure", self.exposure, low=0.0, low_open=True)
        validate.choice("tonemap", self.tonemap, TONEMAPS)
        validate.scalar("bloom", self.bloom, low=0.0)
        validate.scalar("bloom_threshold", self.bloom_threshold, low=0.0)
        validate.flag("dither", self.dither)


@ti.func
def tonemap_value(x, mode: ti.template()):
    y = x
    if ti.static(mode == "aces"):
        y = ti.min(ti.max((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14), 0.0), 1.0)
    elif ti.static(mode == "reinhard"):
        y = x / (1.0 + x)
    else:
        y = ti.min(ti.max(x, 0.0), 1.0)
    return y


def aces_exact(x):
    """The ACES filmic curve (Narkowicz's fit, as tonemap_value has it) in float64 numpy, clamped to [0, 1]."""
    x = np.asarray(x, dtype=np.float64)
    return np.clip((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14), 0.0, 1.0)


def srgb_exact(y):
    """The sRGB encoding (IEC 61966-2-1) in float64 numpy."""
    y = np.asarray(y, dtype=np.float64)
    return np.where(y <= 0.0031308, 12.92 * y, 1.055 * np.power(np.maximum(y, 0.0031308), 1 / 2.4) - 0.055)


@ti.data_oriented
class Post:
    """The bloom chain and the u8 output of one resolution (state), and the kernels that fill them.

    The bloom levels live in one flat field, `chain`: level k, of (w_k, h_k) = half the size above (at
    least 1), at offset o_k, its texel (i, j) at o_k + i h_k + j. One kernel, launched once a frame,
    runs the whole chain and then the encode pass. On a CPU the levels of at most SMALL_LEVEL texels
    run in one serial loop over the levels that reads their geometry at run time, so their down and up
    passes are compiled once whatever their number (one per level, as fields of their own were, cost
    about 20 ms of compilation each); a larger level is a parallel loop of its own, as is every level
    on a GPU. A parallel loop runs over (row, piece of a row) with `pieces` per row, each piece walked
    in memory order: Taichi's CPU backend hands every thread a block of at least THREAD_BLOCK iterations,
    so a loop over level 0's rows alone would run on one thread.

    An upsample onto a level exactly twice the size of the one below (every level of a frame whose
    sides are multiples of 32) walks each row carrying the interpolated columns (_up_row_twice).
    Where the frame is twice level 0 and level 0 twice level 1, the threshold pass also makes level
    1, from level 0's texels as it makes them (first_down = 2). The last upsample, onto the frame,
    is done by the encode pass, which reads the frame anyway; when the frame is exactly twice level
    0 it walks its rows the same way (_row_twice), with or without the bloom, so the two differ by
    the bloom's work alone; else it samples level 0 per pixel. `bloomed` reads back what the encode
    pass tone maps, by the same code.
    """

    LEVELS = 5

    def __init__(self, width: int, height: int):
        self.width, self.height = width, height
        levels, offset, w, h = [], 0, width, height
        for _ in range(self.LEVELS):
            w, h = max(1, w // 2), max(1, h // 2)
            levels.append((offset, w, h))
            offset += w * h
        self.chain_levels = tuple(levels)  # (offset, width, height) per level
        self.chain = ti.Vector.field(3, ti.f32, offset)
        self.geometry = ti.field(ti.i32, (self.LEVELS, 3))  # the tables: filled by the first encode (load_tables)
        # on a CPU the levels from first_small on run on one thread, which costs less than waking the
        # thread pool for their few texels (measured); on a GPU every level is a parallel loop
        cpu = runtime.ensure_init().backend in ("x64", "arm64")
        small = [k for k in range(self.LEVELS) if cpu and levels[k][1] * levels[k][2] <= SMALL_LEVEL]
        self.first_small = small[0] if small else self.LEVELS
        _, w0, h0 = levels[0]
        self.twice = width == 2 * w0 and height == 2 * h0  # the encode pass walks rows, upsampling level 0
        _, w1, h1 = levels[1]
        # level 1 boxed from level 0's texels as they are made: the down passes start at first_down
        self.first_down = 2 if self.twice and w0 == 2 * w1 and h0 == 2 * h1 else 1
        self.threads = runtime.ensure_init().cpu_threads if cpu else None
        self.bayer = ti.field(ti.f32, 16)
        # row 0: sRGB of [0, 1]; row 1: sRGB of ACES of [0, ACES_WHITE], the default tone map in one
        # lookup (its division was a quarter of the encode pass, measured): within 0.05 of a level of
        # the exact curve in the darkest toe, x < 0.01, and within 0.02 above it
        self.srgb_table = ti.field(ti.f32, (2, SRGB_TABLE + 1))
        x = np.linspace(0.0, 1.0, SRGB_TABLE + 1)
        bayer = (np.array(_BAYER, dtype=np.float64) + 0.5) / 16 - 0.5
        srgb = srgb_exact(np.stack([x, aces_exact(ACES_WHITE * x)]))
        # what load_tables copies into the fields, flat: the dither, the sRGB rows, the levels' geometry
        # (small integers, exact in float32)
        self.tables = np.concatenate([bayer, srgb.ravel(), np.asarray(levels, np.float64).ravel()]).astype(np.float32)
        self.tables_loaded = False

    def pieces(self, rows: int, length: int) -> int:
        """How many pieces to cut each of `rows` rows of `length` into for a parallel loop over (row,
        piece): on a CPU enough for every thread to get a block (Taichi hands each at least
        THREAD_BLOCK iterations, so a loop over 256 rows would run on one), on a GPU one per element."""
        if self.threads is None:
            return length
        return max(1, min(length, -(-THREAD_BLOCK * self.threads // rows)))

    @ti.func
    def load_tables(self, tables: ti.template(), load):
        """The dither and sRGB tables and the levels' geometry from `tables` (see __init__) when load:
        done by the first encode (a kernel of its own was one more to compile and load a process)."""
        if load:
            geometry_at = ti.static(16 + 2 * (SRGB_TABLE + 1))
            for k in range(16):
                self.bayer[k] = tables[k]
            for row, k in ti.ndrange(2, SRGB_TABLE + 1):
                self.srgb_table[row, k] = tables[16 + row * (SRGB_TABLE + 1) + k]
            for k, a in ti.ndrange(self.LEVELS, 3):
                self.geometry[k, a] = ti.cast(tables[geometry_at + 3 * k + a], ti.i32)

    @ti.func
    def srgb(self, y):
        """sRGB encoding of y in [0, 1] from the table (linear interpolation)."""
        return self.table(0, y)

    @ti.func
    def table(self, row: ti.template(), y):
        """Row `row` of the sRGB tables at y in [0, 1] of its domain (linear interpolation)."""
        x = ti.min(ti.max(y, 0.0), 1.0) * SRGB_TABLE
        k = ti.min(ti.cast(x, ti.i32), SRGB_TABLE - 1)
        f = x - k
        return self.srgb_table[row, k] * (1.0 - f) + self.srgb_table[row, k + 1] * f

    @ti.func
    def encode_value(self, x, mode: ti.template()):
        """The sRGB encoding in [0, 1] of exposed linear x >= 0 under tone map `mode`."""
        s = 0.0
        if ti.static(mode == "aces"):
            s = self.table(1, x * (1.0 / ACES_WHITE))
        else:
            s = self.srgb(tonemap_value(x, mode))
        return s

    # ------------------------------------------------------------------ the bloom chain

    @ti.func
    def _taps(self, src, cw, ch, i0, j0, fx, fy):
        """Bilinear interpolation in the level at offset src (cw x ch) between texels i0, i0 + 1 and
        j0, j0 + 1 (clamped to the level), fx and fy of the way from the first to the second."""
        value = ti.Vector([0.0, 0.0, 0.0])
        for tap in range(4):  # not unrolled in Python: LLVM does it, and each copy costs compile time
            di, dj = tap >> 1, tap & 1
            a = ti.min(ti.max(i0 + di, 0), cw - 1)
            b = ti.min(ti.max(j0 + dj, 0), ch - 1)
            value += (fx if di else 1.0 - fx) * (fy if dj else 1.0 - fy) * self.chain[src + a * ch + b]
        return value

    @ti.func
    def _upsample(self, src, cw, ch, i, j, width, height):
        """Bilinear sample of the level at offset src (cw x ch) at the centre of pixel (i, j) of a width x
        height grid that spans it."""
        x = (i + 0.5) * cw / width - 0.5
        y = (j + 0.5) * ch / height - 0.5
        i0, j0 = ti.cast(ti.floor(x), ti.i32), ti.cast(ti.floor(y), ti.i32)
        return self._taps(src, cw, ch, i0, j0, x - i0, y - j0)

    @ti.func
    def _coarse_rows(self, src, cw, ch, i):
        """For row i of a grid twice the size of the level at offset src (cw x ch): the offsets of the
        level's rows a and a + 1 (clamped) that its centre lies between, and fx, the weight of the
        second. The centre is at (i + 0.5) / 2 - 0.5 in the level: a = (i - 1) >> 1 plus 0.75 for even
        i, a = i >> 1 plus 0.25 for odd i (_upsample's numbers, without a division)."""
        a = (i - 1) >> 1
        return src + ti.max(a, 0) * ch, src + ti.min(a + 1, cw - 1) * ch, 0.75 - 0.5 * (i & 1)

    @ti.func
    def _between_rows(self, r0, r1, fx, m):
        """X_m = (1 - fx) L[r0 + m] + fx L[r1 + m]: the level's column m between two of its rows."""
        return (1.0 - fx) * self.chain[r0 + m] + fx * self.chain[r1 + m]

    @ti.func
    def _up_row_twice(self, dst, src, cw, ch, i, m0, m1):
        """Texels 2 m0 to 2 m1 - 1 of row i of the level at offset dst (2 cw x 2 ch) plus the bilinear
        upsample of the level at src (cw x ch), walked in order: with X_m from _between_rows (m clamped
        to the level), texel 2m gets 0.25 X_(m-1) + 0.75 X_m and texel 2m + 1 gets 0.75 X_m + 0.25 X_(m+1)
        (_upsample's weights, see _coarse_rows), each X computed once and carried: two reads a texel
        instead of four taps, and no clamps inside the walk."""
        r0, r1, fx = self._coarse_rows(src, cw, ch, i)
        prev = self._between_rows(r0, r1, fx, ti.max(m0 - 1, 0))
        cur = self._between_rows(r0, r1, fx, m0)
        t = dst + i * 2 * ch
        for m in range(m0, m1):
            nxt = self._between_rows(r0, r1, fx, ti.min(m + 1, ch - 1))
            self.chain[t + 2 * m] = self.chain[t + 2 * m] + (0.25 * prev + 0.75 * cur)
            self.chain[t + 2 * m + 1] = self.chain[t + 2 * m + 1] + (0.75 * cur + 0.25 * nxt)
            prev, cur = cur, nxt

    @ti.func
    def _box(self, src, sw, sh, i, j):
        """Texel (i, j) of the 2 x 2 box filter of the level at offset src (sw x sh), edges clamped."""
        total = ti.Vector([0.0, 0.0, 0.0])
        for tap in range(4):
            di, dj = tap >> 1, tap & 1
            total += self.chain[src + ti.min(2 * i + di, sw - 1) * sh + ti.min(2 * j + dj, sh - 1)]
        return 0.25 * total

    @ti.func
    def _hdr_texel(self, hdr: ti.template(), i, j):
        """hdr[i, j], clamped to the frame unless it is exactly twice level 0 (then always inside)."""
        a, b = i, j
        if ti.static(not self.twice):
            a, b = ti.min(i, hdr.shape[0] - 1), ti.min(j, hdr.shape[1] - 1)
        return hdr[a, b]

    @ti.func
    def _threshold_texel(self, hdr: ti.template(), threshold, i, j):
        """Level 0's texel (i, j): the 2 x 2 box filter of the part of hdr above the threshold, each
        pixel c weighted by max(lum - threshold, 0) / lum (a soft knee on luminance)."""
        total = ti.Vector([0.0, 0.0, 0.0])
        for tap in range(4):
            di, dj = tap >> 1, tap & 1
            c = self._hdr_texel(hdr, 2 * i + di, 2 * j + dj)
            lum = 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]
            if lum > threshold:  # below it the weight is 0: most pixels of a dark frame
                total += c * (ti.max(lum - threshold, 0.0) / ti.max(lum, 1e-6))
        return 0.25 * total

    @ti.func
    def _threshold_down(self, hdr: ti.template(), threshold):
        """Level 0 from hdr, one parallel loop; where first_down is 2, level 1 too, each of its texels
        the box filter (as _box, in the same order) of the four of level 0 just made."""
        o0, w0, h0 = ti.static(self.chain_levels[0])
        o1, w1, h1 = ti.static(self.chain_levels[1])
        if ti.static(self.first_down == 2):
            n = ti.static(self.pieces(w1, h1))
            for i, s in ti.ndrange(w1, n):
                for j in range(s * h1 // n, (s + 1) * h1 // n):
                    total = ti.Vector([0.0, 0.0, 0.0])
                    for tap in range(4):  # one inlined copy of the texel's code, not four
                        di, dj = tap >> 1, tap & 1
                        texel = self._threshold_texel(hdr, threshold, 2 * i + di, 2 * j + dj)
                        self.chain[o0 + (2 * i + di) * h0 + 2 * j + dj] = texel
                        total += texel
                    self.chain[o1 + i * h1 + j] = 0.25 * total
        else:
            n = ti.static(self.pieces(w0, h0))
            for i, s in ti.ndrange(w0, n):
                for j in range(s * h0 // n, (s + 1) * h0 // n):
                    self.chain[o0 + i * h0 + j] = self._threshold_texel(hdr, threshold, i, j)

    @ti.func
    def _down_large(self, k: ti.template()):
        """Level k, one parallel loop: the box filter of level k - 1."""
        src, sw, sh = ti.static(self.chain_levels[k - 1])
        dst, dw, dh = ti.static(self.chain_levels[k])
        n = ti.static(self.pieces(dw, dh))
        for i, s in ti.ndrange(dw, n):
            for j in range(s * dh // n, (s + 1) * dh // n):
                self.chain[dst + i * dh + j] = self._box(src, sw, sh, i, j)

    @ti.func
    def _up_large(self, k: ti.template()):
        """Level k, one parallel loop: plus the upsample of level k + 1 (which holds all below it)."""
        dst, dw, dh = ti.static(self.chain_levels[k])
        src, cw, ch = ti.static(self.chain_levels[k + 1])
        if ti.static(dw == 2 * cw and dh == 2 * ch):
            n = ti.static(self.pieces(dw, ch))
            for i, s in ti.ndrange(dw, n):
                self._up_row_twice(dst, src, cw, ch, i, s * ch // n, (s + 1) * ch // n)
        else:
            n = ti.static(self.pieces(dw, dh))
            for i, s in ti.ndrange(dw, n):
                for j in range(s * dh // n, (s + 1) * dh // n):
                    t = dst + i * dh + j  # no +=: Taichi makes that an atomic add in a parallel loop
                    self.chain[t] = self.chain[t] + self._upsample(src, cw, ch, i, j, dw, dh)

    @ti.func
    def _small_levels(self):
        """The levels from first_small on, down then up, in one serial loop over the levels (their
        geometry read at run time, so each pass is compiled once)."""
        first, levels = ti.static(self.first_small, self.LEVELS)
        ti.loop_config(serialize=True)
        for _ in range(1):
            for k in range(max(first, self.first_down), levels):  # the levels above come from hdr
                src, sw, sh = self.geometry[k - 1, 0], self.geometry[k - 1, 1], self.geometry[k - 1, 2]
                dst, dw, dh = self.geometry[k, 0], self.geometry[k, 1], self.geometry[k, 2]
                for i, j in ti.ndrange(dw, dh):
                    self.chain[dst + i * dh + j] = self._box(src, sw, sh, i, j)
            for m in range(levels - 1 - first):
                k = levels - 2 - m  # coarsest first
                src, cw, ch = self.geometry[k + 1, 0], self.geometry[k + 1, 1], self.geometry[k + 1, 2]
                dst, dw, dh = self.geometry[k, 0], self.geometry[k, 1], self.geometry[k, 2]
                if dw == 2 * cw and dh == 2 * ch:
                    for i in range(dw):
                        self._up_row_twice(dst, src, cw, ch, i, 0, ch)
                else:
                    for i, j in ti.ndrange(dw, dh):
                        t = dst + i * dh + j
                        self.chain[t] = self.chain[t] + self._upsample(src, cw, ch, i, j, dw, dh)

    @ti.func
    def _bloom_chain(self, hdr: ti.template(), threshold):
        """Threshold and down into level 0, down the levels, then up from the coarsest to level 0:
        the large levels one parallel loop each, the small ones (first_small on) one serial loop."""
        self._threshold_down(hdr, threshold)
        for k in ti.static(range(self.first_down, max(self.first_small, self.first_down))):
            self._down_large(k)
        if ti.static(self.first_small < self.LEVELS):
            self._small_levels()
        for k in ti.static(range(min(self.first_small, self.LEVELS - 1) - 1, -1, -1)):  # the coarsest has none below
            self._up_large(k)

    # ------------------------------------------------------------------ encode

    @ti.func
    def _write(self, i, j, x, mode: ti.template(), dither: ti.template(), frame: ti.template()):
        """Tone map, sRGB-encode, dither and store exposed linear colour x as pixel (i, j) of frame
        ((H, W, 3) u8, rows top down)."""
        shift = 0.0
        if ti.static(dither):
            shift = self.bayer[(j % 4) * 4 + i % 4]
        pixel = ti.Vector([0, 0, 0], ti.u8)
        for c in ti.static(range(3)):  # per channel: as vector operations it ran 9 % slower (measured)
            s = self.encode_value(ti.max(x[c], 0.0), mode)
            pixel[c] = ti.cast(ti.min(ti.max(ti.floor(s * 255.0 + 0.5 + shift), 0.0), 255.0), ti.u8)
        for c in ti.static(range(3)):
            frame[self.height - 1 - j, i, c] = pixel[c]

    @ti.func
    def _bloomed(self, hdr: ti.template(), i, j, strength, bloom: ti.template()):
        x = hdr[i, j]
        if ti.static(bloom):
            offset, cw, ch = ti.static(self.chain_levels[0])
            x = x + strength * self._upsample(offset, cw, ch, i, j, self.width, self.height)
        return x

    @ti.func
    def _emit(
        self, i, j, x, exposure, mode: ti.template(), dither: ti.template(), out: ti.template(), frame: ti.template()
    ):
        """Pixel (i, j) of the bloomed hdr x: encoded into frame, or where out is an array, stored there."""
        if ti.static(isinstance(out, int)):
            self._write(i, j, x * exposure, mode, dither, frame)
        else:
            for c in ti.static(range(3)):
                out[i, j, c] = x[c]

    @ti.func
    def _row_twice(
        self,
        hdr: ti.template(),
        i,
        m0,
        m1,
        strength,
        bloom: ti.template(),
        exposure,
        mode: ti.template(),
        dither: ti.template(),
        out: ti.template(),
        frame: ti.template(),
    ):
        """Pixels 2 m0 to 2 m1 - 1 of row i of hdr, two a step, plus (if bloom) strength times the
        upsample of level 0, the frame being exactly twice its size, walked as in _up_row_twice."""
        src, cw, ch = ti.static(self.chain_levels[0])
        r0, r1, fx = self._coarse_rows(src, cw, ch, i)
        prev = ti.Vector([0.0, 0.0, 0.0])
        cur = ti.Vector([0.0, 0.0, 0.0])
        if ti.static(bloom):
            prev = self._between_rows(r0, r1, fx, ti.max(m0 - 1, 0))
            cur = self._between_rows(r0, r1, fx, m0)
        for m in range(m0, m1):
            even, odd = hdr[i, 2 * m], hdr[i, 2 * m + 1]
            if ti.static(bloom):
                nxt = self._between_rows(r0, r1, fx, ti.min(m + 1, ch - 1))
                even += strength * (0.25 * prev + 0.75 * cur)
                odd += strength * (0.75 * cur + 0.25 * nxt)
                prev, cur = cur, nxt
            self._emit(i, 2 * m, even, exposure, mode, dither, out, frame)
            self._emit(i, 2 * m + 1, odd, exposure, mode, dither, out, frame)

    @ti.func
    def _finish(
        self,
        hdr: ti.template(),
        exposure,
        mode: ti.template(),
        dither: ti.template(),
        strength,
        bloom: ti.template(),
        out: ti.template(),
        frame: ti.template(),
    ):
        """Every pixel of hdr, bloomed if bloom, through _emit (out: 0 for the frame, or an array). A
        frame twice level 0 is walked in pieces of rows with or without the bloom, the same loop
        either way (it is also the cheaper one for the encoding alone, measured)."""
        if ti.static(self.twice):
            ch = ti.static(self.chain_levels[0][2])
            n = ti.static(self.pieces(self.width, ch))
            for i, s in ti.ndrange(self.width, n):
                m0, m1 = s * ch // n, (s + 1) * ch // n
                self._row_twice(hdr, i, m0, m1, strength, bloom, exposure, mode, dither, out, frame)
        else:
            for i, j in hdr:
                self._emit(i, j, self._bloomed(hdr, i, j, strength, bloom), exposure, mode, dither, out, frame)

    @ti.kernel
    def _encode(
        self,
        hdr: ti.template(),
        exposure: float,
        mode: ti.template(),
        dither: ti.template(),
        strength: float,
        threshold: float,
        bloom: ti.template(),
        frame: ti.types.ndarray(dtype=ti.u8, ndim=3),
        tables: ti.types.ndarray(),
        load: ti.i32,
    ):
        """The frame into `frame`: one kernel, the tables first if load, the bloom chain's passes
        first if bloom."""
        self.load_tables(tables, load)
        if ti.static(bloom):
            self._bloom_chain(hdr, threshold)
        self._finish(hdr, exposure, mode, dither, strength, bloom, 0, frame)

    @ti.kernel
    def _read_bloomed(
        self,
        hdr: ti.template(),
        out: ti.types.ndarray(),
        strength: float,
        threshold: float,
        tables: ti.types.ndarray(),
        load: ti.i32,
    ):
        self.load_tables(tables, load)
        self._bloom_chain(hdr, threshold)
        self._finish(hdr, 1.0, "clamp", False, strength, True, out, 0)

    def bloomed(self, hdr, look: Look) -> np.ndarray:
        """hdr with look's bloom added, as the tone map sees it: a (W, H, 3) float32 array indexed
        [i, j] with j up, like hdr (which is left as it is). The encode pass's own code computes it."""
        out = np.empty((self.width, self.height, 3), np.float32)
        self._with_tables(self._read_bloomed, hdr, out, look.bloom, look.bloom_threshold)
        return out

    def _with_tables(self, kernel, *args) -> None:
        """kernel(*args, tables, load): the first launch loads the tables (load_tables)."""
        kernel(*args, self.tables, int(not self.tables_loaded))
        self.tables_loaded = True  # by the launch that has run

    def finish(self, hdr, look: Look, out: np.ndarray | None = None) -> np.ndarray:
        """The (H, W, 3) u8 frame of hdr under look, written into out (a C-contiguous array of that
        shape, e.g. a row of the animation's frames) or a new array; hdr is left as it is."""
        frame = np.empty((self.height, self.width, 3), np.uint8) if out is None else out
        bloom = look.bloom > 0
        self._with_tables(
            self._encode, hdr, look.exposure, look.tonemap, look.dither, look.bloom, look.bloom_threshold, bloom, frame
        )
        return frame


def srgb_to_linear(value):
    """Inverse of the sRGB encoding, for colours given as sRGB in [0, 1] (numpy)."""
    v = np.asarray(value, dtype=np.float64)
    return np.where(v <= 0.04045, v / 12.92, ((v + 0.055) / 1.055) ** 2.4)
