"""Depth of field on the opaque layers: a gather over each pixel's circle of confusion.

The splatting layers widen their own footprints (render.raster); what the opaque layers (a floor,
quads) leave in the frame is blurred here, after them and before the translucent and additive
layers are drawn over it. A pixel at depth z has the circle of confusion of radius
c = (aperture / 2) f |1/focus - 1/z| px (render.camera). Where c >= MIN_RADIUS its colour becomes
the mean of SAMPLES taps on a golden-angle (Vogel) disc of radius c,

    tap k at r_k = c sqrt((k + 0.5) / SAMPLES), angle k x 2.39996 rad,

each tap weighted by whether its own circle reaches back this far, w = clamp(c_tap - r_k + 1, 0,
1) (so a sharp object in focus does not bleed into the blur around it), and the pixel itself
weight 1. Pixels no opaque layer covers (the background's smooth gradient) are left as they are.
A gather: a blurred foreground does not spread over a sharp background beyond its own pixels.
"""

import math

import taichi as ti

from render.raster import FAR

SAMPLES = 8
MIN_RADIUS = 1.0  # px: a circle of confusion smaller than this (a blur within a pixel) leaves it as it is
GOLDEN_ANGLE = math.pi * (3.0 - math.sqrt(5.0))
# per tap: its radius on the unit disc and its offset (x, y) there
TAPS = tuple(
    (math.sqrt((k + 0.5) / SAMPLES),)
    + tuple(math.sqrt((k + 0.5) / SAMPLES) * f(k * GOLDEN_ANGLE) for f in (math.cos, math.sin))
    for k in range(SAMPLES)
)


def defocus(raster, cam) -> None:
    """Blur what the opaque layers drew by the camera's depth of field. Launched even for a pinhole
    (every circle is then 0, every pixel left as it is), so an aperture re-tuned from 0 compiles
    nothing."""
    if "defocus" not in raster.extras:
        raster.extras["defocus"] = ti.Vector.field(3, ti.f32, (raster.width, raster.height))
    _gather(raster.hdr, raster.depth, raster.extras["defocus"], cam)


@ti.func
def _coc(cam: ti.template(), z):
    return cam[17] * ti.abs(cam[18] - 1.0 / ti.max(z, 1e-6))


@ti.kernel
def _gather(hdr: ti.template(), depth: ti.template(), out: ti.template(), cam: ti.types.ndarray()):
    """out = the blurred pixels where the circle is wide enough, then copied back into hdr (a
    second loop: the first reads the neighbours it must not overwrite)."""
    width, height = hdr.shape
    for i, j in hdr:
        z = depth[i, j]
        c = _coc(cam, z)
        if z < FAR and c >= MIN_RADIUS:
            total, weight = hdr[i, j], 1.0
            for k in ti.static(range(SAMPLES)):  # a short loop, unrolled: its offsets are constants
                r = c * TAPS[k][0]
                a = ti.min(ti.max(ti.cast(ti.round(i + c * TAPS[k][1]), ti.i32), 0), width - 1)
                b = ti.min(ti.max(ti.cast(ti.round(j + c * TAPS[k][2]), ti.i32), 0), height - 1)
                w = ti.min(ti.max(_coc(cam, depth[a, b]) - r + 1.0, 0.0), 1.0)
                total += w * hdr[a, b]
                weight += w
            out[i, j] = total / weight
    for i, j in hdr:
        z = depth[i, j]
        if z < FAR and _coc(cam, z) >= MIN_RADIUS:
            hdr[i, j] = out[i, j]
