"""Post-processing: HDR buffer -> bloom -> exposure -> tone map -> exact sRGB -> dither -> u8.

- bloom: the part above a threshold (soft knee on luminance) is box-filtered down a chain of
  half-resolution levels, then tent-filtered back up, adding each level (Jimenez 2014), so a
  one-pixel spark gets both a tight glow and a wide halo; added back times `strength`. The levels
  share one field and one kernel; the last upsample is done by the encode pass, so hdr is read,
  never written.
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

import fx
from fx import validate

TONEMAPS = ("aces", "reinhard", "clamp")
SRGB_TABLE = 4096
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


def srgb_exact(y):
    """The sRGB encoding (IEC 61966-2-1) in float64 numpy."""
    y = np.asarray(y, dtype=np.float64)
    return np.where(y <= 0.0031308, 12.92 * y, 1.055 * np.power(np.maximum(y, 0.0031308), 1 / 2.4) - 0.055)


@ti.data_oriented
class Post:
    """The bloom chain and the u8 output of one resolution (state), and the kernels that fill them.

    The bloom levels live in one flat field, `chain`: level k, of (w_k, h_k) = half the size above
    (at least 1), at offset o_k, its texel (i, j) at o_k + i h_k + j. One kernel, launched once a
    frame, runs the whole chain. On a CPU the levels of at most SMALL_LEVEL texels run in one serial
    loop over the levels that reads their geometry at run time, so their down and up passes are
    compiled once whatever their number (one per level, as fields of their own were, cost about
    20 ms of compilation each); a larger level is a parallel loop of its own, as is every level on
    a GPU. The last upsample, onto the frame, is done by the encode pass, which reads the frame
    anyway; when the frame is exactly twice level 0's size it is split in two linear passes (the
    same bilinear weights, rounded in another order): along j by the pass that finishes level 0,
    into `columns` (w_0 x H), and along i by the encode pass, which then reads two neighbours in
    the order it walks instead of four anywhere (measured: a third of the bloom's time in a frame).
    """

    LEVELS = 5

    def __init__(self, width: int, height: int):
        self.width, self.height = width, height
        self.out8 = ti.Vector.field(3, ti.u8, (height, width))
        levels, offset, w, h = [], 0, width, height
        for _ in range(self.LEVELS):
            w, h = max(1, w // 2), max(1, h // 2)
            levels.append((offset, w, h))
            offset += w * h
        self.chain_levels = tuple(levels)  # (offset, width, height) per level
        self.chain = ti.Vector.field(3, ti.f32, offset)
        self.geometry = ti.field(ti.i32, (self.LEVELS, 3))
        self.geometry.from_numpy(np.array(levels, dtype=np.int32))
        # on a CPU the levels from first_small on run on one thread, which costs less than waking the
        # thread pool for their few texels (measured); on a GPU every level is a parallel loop
        cpu = fx.runtime.ensure_init().backend in ("x64", "arm64")
        small = [k for k in range(self.LEVELS) if cpu and levels[k][1] * levels[k][2] <= SMALL_LEVEL]
        self.first_small = small[0] if small else self.LEVELS
        _, w0, h0 = levels[0]
        self.twice = width == 2 * w0 and height == 2 * h0 and self.first_small > 0  # level 0 a loop of its own
        if self.twice:
            self.columns = ti.Vector.field(3, ti.f32, (w0, height))
        self.bayer = ti.field(ti.f32, 16)
        self.srgb_table = ti.field(ti.f32, SRGB_TABLE + 1)
        self._load_tables(
            (np.array(_BAYER, dtype=np.float32) + 0.5) / 16 - 0.5,
            srgb_exact(np.linspace(0.0, 1.0, SRGB_TABLE + 1)).astype(np.float32),
        )

    @ti.kernel
    def _load_tables(self, bayer: ti.types.ndarray(), srgb: ti.types.ndarray()):
        for k in range(16):
            self.bayer[k] = bayer[k]
        for k in range(SRGB_TABLE + 1):
            self.srgb_table[k] = srgb[k]

    @ti.func
    def srgb(self, y):
        """sRGB encoding of y in [0, 1] from the table (linear interpolation)."""
        x = ti.min(ti.max(y, 0.0), 1.0) * SRGB_TABLE
        k = ti.min(ti.cast(x, ti.i32), SRGB_TABLE - 1)
        f = x - k
        return self.srgb_table[k] * (1.0 - f) + self.srgb_table[k + 1] * f

    # ------------------------------------------------------------------ the bloom chain

    @ti.func
    def _taps(self, src, cw, ch, i0, j0, fx, fy):
        """Bilinear interpolation in the level at offset src (cw x ch) between texels i0, i0 + 1 and
        j0, j0 + 1 (clamped to the level), fx and fy of the way from the first to the second."""
        value = ti.Vector([0.0, 0.0, 0.0])
        for di, dj in ti.static(ti.ndrange(2, 2)):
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
    def _upsample_twice(self, src, cw, ch, i, j):
        """_upsample onto a grid of exactly twice the level's size: (i + 0.5) / 2 - 0.5 is texel
        (i - 1) >> 1 plus 0.75 for even i, texel i >> 1 plus 0.25 for odd i (the same numbers)."""
        fx, fy = 0.75 - 0.5 * (i & 1), 0.75 - 0.5 * (j & 1)
        return self._taps(src, cw, ch, (i - 1) >> 1, (j - 1) >> 1, fx, fy)

    @ti.func
    def _box(self, src, sw, sh, i, j):
        """Texel (i, j) of the 2 x 2 box filter of the level at offset src (sw x sh), edges clamped."""
        total = ti.Vector([0.0, 0.0, 0.0])
        for di, dj in ti.static(ti.ndrange(2, 2)):
            total += self.chain[src + ti.min(2 * i + di, sw - 1) * sh + ti.min(2 * j + dj, sh - 1)]
        return 0.25 * total

    @ti.func
    def _threshold_down(self, hdr: ti.template(), threshold):
        """Level 0: the half-resolution box filter of the part of hdr above the threshold, each pixel
        weighted by max(lum - threshold, 0) / lum (a soft knee on luminance)."""
        offset, w, h = ti.static(self.chain_levels[0])
        for i in range(w):  # rows in parallel, each in order (cheaper here than a 2-D range)
            for j in range(h):
                total = ti.Vector([0.0, 0.0, 0.0])
                for di, dj in ti.static(ti.ndrange(2, 2)):
                    c = hdr[ti.min(2 * i + di, hdr.shape[0] - 1), ti.min(2 * j + dj, hdr.shape[1] - 1)]
                    lum = 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]
                    if lum > threshold:  # below it the weight is 0: most pixels of a dark frame
                        total += c * (ti.max(lum - threshold, 0.0) / ti.max(lum, 1e-6))
                self.chain[offset + i * h + j] = 0.25 * total

    @ti.func
    def _down_large(self, k: ti.template()):
        """Level k, one parallel loop: the box filter of level k - 1."""
        src, sw, sh = ti.static(self.chain_levels[k - 1])
        dst, dw, dh = ti.static(self.chain_levels[k])
        for i in range(dw):
            for j in range(dh):
                self.chain[dst + i * dh + j] = self._box(src, sw, sh, i, j)

    @ti.func
    def _up_large(self, k: ti.template()):
        """Level k, one parallel loop: plus the upsample of level k + 1 (which holds all below it). For
        level 0 of a frame twice its size, also its upsample along j onto the frame's rows: columns."""
        dst, dw, dh = ti.static(self.chain_levels[k])
        src, cw, ch = ti.static(self.chain_levels[k + 1])
        for i in range(dw):
            last = ti.Vector([0.0, 0.0, 0.0])
            for j in range(dh):
                t = dst + i * dh + j  # no +=: Taichi makes that an atomic add in a parallel loop
                value = self.chain[t]
                if ti.static(dw == 2 * cw and dh == 2 * ch):
                    value = value + self._upsample_twice(src, cw, ch, i, j)
                else:
                    value = value + self._upsample(src, cw, ch, i, j, dw, dh)
                self.chain[t] = value
                if ti.static(k == 0 and self.twice):
                    # frame rows 2j - 1 and 2j lie a quarter of a texel either side of j - 1 / 2
                    if j == 0:
                        last = value
                    else:
                        self.columns[i, 2 * j - 1] = 0.75 * last + 0.25 * value
                    self.columns[i, 2 * j] = 0.25 * last + 0.75 * value
                    last = value
            if ti.static(k == 0 and self.twice):
                self.columns[i, 2 * dh - 1] = last

    @ti.func
    def _small_levels(self):
        """The levels from first_small on, down then up, in one serial loop over the levels (their
        geometry read at run time, so each pass is compiled once)."""
        first, levels = ti.static(self.first_small, self.LEVELS)
        ti.loop_config(serialize=True)
        for _ in range(1):
            for k in range(max(first, 1), levels):  # level 0 comes from hdr
                src, sw, sh = self.geometry[k - 1, 0], self.geometry[k - 1, 1], self.geometry[k - 1, 2]
                dst, dw, dh = self.geometry[k, 0], self.geometry[k, 1], self.geometry[k, 2]
                for i, j in ti.ndrange(dw, dh):
                    self.chain[dst + i * dh + j] = self._box(src, sw, sh, i, j)
            for m in range(levels - 1 - first):
                k = levels - 2 - m  # coarsest first
                src, cw, ch = self.geometry[k + 1, 0], self.geometry[k + 1, 1], self.geometry[k + 1, 2]
                dst, dw, dh = self.geometry[k, 0], self.geometry[k, 1], self.geometry[k, 2]
                twice = dw == 2 * cw and dh == 2 * ch
                for i, j in ti.ndrange(dw, dh):
                    t = dst + i * dh + j
                    if twice:
                        self.chain[t] = self.chain[t] + self._upsample_twice(src, cw, ch, i, j)
                    else:
                        self.chain[t] = self.chain[t] + self._upsample(src, cw, ch, i, j, dw, dh)

    @ti.kernel
    def _bloom_chain(self, hdr: ti.template(), threshold: float):
        """Threshold and down into level 0, down the levels, then up from the coarsest to level 0:
        the large levels one parallel loop each, the small ones (first_small on) one serial loop."""
        self._threshold_down(hdr, threshold)
        for k in ti.static(range(1, max(self.first_small, 1))):
            self._down_large(k)
        if ti.static(self.first_small < self.LEVELS):
            self._small_levels()
        for k in ti.static(range(self.first_small - 1, -1, -1)):
            self._up_large(k)

    # ------------------------------------------------------------------ encode

    @ti.func
    def _write(self, i, j, x, mode: ti.template(), dither: ti.template()):
        """Tone map, sRGB-encode, dither and store exposed linear colour x as pixel (i, j)."""
        shift = 0.0
        if ti.static(dither):
            shift = self.bayer[(j % 4) * 4 + i % 4]
        pixel = ti.Vector([0, 0, 0], ti.u8)
        for c in ti.static(range(3)):
            s = self.srgb(tonemap_value(ti.max(x[c], 0.0), mode))
            pixel[c] = ti.cast(ti.min(ti.max(ti.floor(s * 255.0 + 0.5 + shift), 0.0), 255.0), ti.u8)
        self.out8[self.height - 1 - j, i] = pixel

    @ti.func
    def _bloomed(self, hdr: ti.template(), i, j, strength, bloom: ti.template()):
        x = hdr[i, j]
        if ti.static(bloom):
            offset, cw, ch = ti.static(self.chain_levels[0])
            x = x + strength * self._upsample(offset, cw, ch, i, j, self.width, self.height)
        return x

    @ti.kernel
    def _encode(
        self,
        hdr: ti.template(),
        exposure: float,
        mode: ti.template(),
        dither: ti.template(),
        strength: float,
        bloom: ti.template(),
    ):
        offset, cw, ch = ti.static(self.chain_levels[0])
        if ti.static(bloom and self.twice):
            for i, j in hdr:
                a, fx = (i - 1) >> 1, 0.75 - 0.5 * (i & 1)
                value = (1.0 - fx) * self.columns[ti.max(a, 0), j] + fx * self.columns[ti.min(a + 1, cw - 1), j]
                self._write(i, j, (hdr[i, j] + strength * value) * exposure, mode, dither)
        else:
            for i, j in hdr:
                self._write(i, j, self._bloomed(hdr, i, j, strength, bloom) * exposure, mode, dither)

    @ti.kernel
    def _read_bloomed(self, hdr: ti.template(), out: ti.types.ndarray(), strength: float):
        for i, j in hdr:
            x = self._bloomed(hdr, i, j, strength, True)
            for c in ti.static(range(3)):
                out[i, j, c] = x[c]

    def bloomed(self, hdr, look: Look) -> np.ndarray:
        """hdr with look's bloom added, as the tone map sees it: a (W, H, 3) float32 array indexed
        [i, j] with j up, like hdr (which is left as it is)."""
        out = np.empty((self.width, self.height, 3), np.float32)
        self._bloom_chain(hdr, look.bloom_threshold)
        self._read_bloomed(hdr, out, look.bloom)
        return out

    def finish(self, hdr, look: Look) -> np.ndarray:
        """The (H, W, 3) u8 frame of hdr under look (hdr itself is left as it is)."""
        bloom = look.bloom > 0
        if bloom:
            self._bloom_chain(hdr, look.bloom_threshold)
        self._encode(hdr, look.exposure, look.tonemap, look.dither, look.bloom, bloom)
        return self.out8.to_numpy()


def srgb_to_linear(value):
    """Inverse of the sRGB encoding, for colours given as sRGB in [0, 1] (numpy)."""
    v = np.asarray(value, dtype=np.float64)
    return np.where(v <= 0.04045, v / 12.92, ((v + 0.055) / 1.055) ** 2.4)
