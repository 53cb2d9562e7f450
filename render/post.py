"""Post-processing: HDR buffer -> bloom -> exposure -> tone map -> exact sRGB -> dither -> u8.

- bloom: the part above a threshold (soft knee on luminance) is box-filtered down a chain of
  half-resolution levels, then tent-filtered back up, adding each level (Jimenez 2014), so a
  one-pixel spark gets both a tight glow and a wide halo; added back times `strength`.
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

from fx import validate

TONEMAPS = ("aces", "reinhard", "clamp")
SRGB_TABLE = 4096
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
    """Bloom levels and the u8 output of one resolution (state), and the kernels that fill them."""

    LEVELS = 5

    def __init__(self, width: int, height: int):
        self.width, self.height = width, height
        self.out8 = ti.Vector.field(3, ti.u8, (height, width))
        self.levels = []
        w, h = width, height
        for _ in range(self.LEVELS):
            w, h = max(1, w // 2), max(1, h // 2)
            self.levels.append((ti.Vector.field(3, ti.f32, (w, h)), ti.Vector.field(3, ti.f32, (w, h))))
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

    @ti.kernel
    def _bright_down(self, hdr: ti.template(), out: ti.template(), threshold: float):
        """Half-resolution box filter of the part of hdr above the threshold (soft knee)."""
        for i, j in out:
            total = ti.Vector([0.0, 0.0, 0.0])
            for di, dj in ti.static(ti.ndrange(2, 2)):
                c = hdr[ti.min(2 * i + di, hdr.shape[0] - 1), ti.min(2 * j + dj, hdr.shape[1] - 1)]
                lum = 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]
                total += c * (ti.max(lum - threshold, 0.0) / ti.max(lum, 1e-6))
            out[i, j] = 0.25 * total

    @ti.kernel
    def _down(self, src: ti.template(), out: ti.template()):
        for i, j in out:
            total = ti.Vector([0.0, 0.0, 0.0])
            for di, dj in ti.static(ti.ndrange(2, 2)):
                total += src[ti.min(2 * i + di, src.shape[0] - 1), ti.min(2 * j + dj, src.shape[1] - 1)]
            out[i, j] = 0.25 * total

    @ti.kernel
    def _up_add(self, coarse: ti.template(), fine: ti.template(), out: ti.template(), gain: float):
        """out = fine + gain * bilinear(coarse) (out may be fine itself)."""
        for i, j in out:
            x = (i + 0.5) * coarse.shape[0] / out.shape[0] - 0.5
            y = (j + 0.5) * coarse.shape[1] / out.shape[1] - 0.5
            i0, j0 = ti.cast(ti.floor(x), ti.i32), ti.cast(ti.floor(y), ti.i32)
            fx, fy = x - i0, y - j0
            value = ti.Vector([0.0, 0.0, 0.0])
            for di, dj in ti.static(ti.ndrange(2, 2)):
                a = ti.min(ti.max(i0 + di, 0), coarse.shape[0] - 1)
                b = ti.min(ti.max(j0 + dj, 0), coarse.shape[1] - 1)
                value += (fx if di else 1.0 - fx) * (fy if dj else 1.0 - fy) * coarse[a, b]
            out[i, j] = fine[i, j] + gain * value

    def bloom(self, hdr, strength: float, threshold: float) -> None:
        """Add the bloom of hdr into hdr (see the module docstring)."""
        downs = [down for down, _ in self.levels]
        self._bright_down(hdr, downs[0], threshold)
        for k in range(1, len(downs)):
            self._down(downs[k - 1], downs[k])
        up = downs[-1]
        for k in range(len(downs) - 2, -1, -1):
            target = self.levels[k][1]
            self._up_add(up, downs[k], target, 1.0)
            up = target
        self._up_add(up, hdr, hdr, strength)

    @ti.kernel
    def _encode(self, hdr: ti.template(), exposure: float, mode: ti.template(), dither: ti.template()):
        for i, j in hdr:
            x = hdr[i, j] * exposure
            shift = 0.0
            if ti.static(dither):
                shift = self.bayer[(j % 4) * 4 + i % 4]
            pixel = ti.Vector([0, 0, 0], ti.u8)
            for c in ti.static(range(3)):
                s = self.srgb(tonemap_value(ti.max(x[c], 0.0), mode))
                pixel[c] = ti.cast(ti.min(ti.max(ti.floor(s * 255.0 + 0.5 + shift), 0.0), 255.0), ti.u8)
            self.out8[self.height - 1 - j, i] = pixel

    def finish(self, hdr, look: Look) -> np.ndarray:
        """The (H, W, 3) u8 frame of hdr under look (bloom is added into hdr)."""
        if look.bloom > 0:
            self.bloom(hdr, look.bloom, look.bloom_threshold)
        self._encode(hdr, look.exposure, look.tonemap, look.dither)
        return self.out8.to_numpy()


def srgb_to_linear(value):
    """Inverse of the sRGB encoding, for colours given as sRGB in [0, 1] (numpy)."""
    v = np.asarray(value, dtype=np.float64)
    return np.where(v <= 0.04045, v / 12.92, ((v + 0.055) / 1.055) ** 2.4)
