"""LightShaft: a beam of light through dusty air, seen by its single scattering.

The beam runs from `start` along the unit axis a for `length` m, with a gaussian profile of sigma
`width` m about its axis. The light scattered towards the camera along a pixel's ray r(t) = e + t u,
up to the nearest opaque surface (the depth buffer) or `reach` m, is (single scattering, an
optically thin medium, so no extinction)

    L = color x density x p(cos theta) x integral exp(-d(t)^2 / (2 width^2)) dt

over the part of the ray whose foot on the axis, s(t) = (r(t) - start) . a, lies in [0, length];
d(t) is the ray's distance from the axis. d^2 is quadratic in t, d^2 = A t^2 + 2 B t + C with
A = 1 - (u . a)^2, B = q . u - (q . a)(u . a), C = |q|^2 - (q . a)^2, q = e - start, so the
integral is closed-form, a gaussian's:

    exp(-(C - B^2 / A) / (2 w^2)) sqrt(pi / 2) (w / sqrt(A)) [erf((A t + B) / (w sqrt(2 A)))]_t0^t1

p is the Henyey-Greenstein phase function, p(cos) = (1 - g^2) / (4 pi (1 + g^2 - 2 g cos)^1.5),
with cos theta = a . (-u) between the light's direction and the way to the camera (g > 0: dust
scatters forward, so the shaft glows brighter looking into the light). Where the beam meets a
floor it lights it: `pool` x color x albedo x exp(-d^2 / (2 width^2)) at the floor point, albedo the
floor's there (render.Floor keeps it).
erf: Abramowitz and Stegun 7.1.26 (error below 1.5e-7). The scattering is smooth across the beam
(its sigma is tens of pixels), so it is traced at the centres of BLOCK x BLOCK pixel blocks (to
the block's nearest surface) and interpolated bilinearly: a sixteenth of the rays (the patch's
light too, before the floor's albedo, which is per pixel); the full-size pass touches only each
row's stretch that the beam reaches.
"""

import dataclasses
import math

import numpy as np
import taichi as ti

from fx import validate, vec3
from fx.errors import ParameterError
from render import floor_trace
from render.raster import FAR, pixel_ray

BLOCK = 4  # the scattering is traced at the centres of BLOCK x BLOCK pixel blocks
NO_ALBEDO = np.zeros((3, 1, 1), np.float32)  # _compose's floor arguments when no floor is drawn (unread)
NO_TRACE = np.zeros((floor_trace.TRACED_WIDTH, 1, 1), np.float32)
CUTOFF = 16.0  # rays that pass more than 4 sigma from the axis see none of the beam (below exp(-8) of its peak)


@dataclasses.dataclass(frozen=True)
class LightShaft:
    """A volumetric beam of light (parameters). start, end: (3,) m, the beam's axis from where the
    light enters to where it is aimed (it runs on past `end` by `overshoot` of its length, so an
    opaque surface at `end` cuts it). width: m, the profile's sigma. color: linear RGB, the beam's
    light. density: the air's scattering per m (>= 0; brightness scales with it). anisotropy: the
    phase function's g in (-1, 1). pool: the brightness of the lit patch on surfaces it hits (0:
    none). reach: m, how far along a ray with no surface the air scatters."""

    start: tuple
    end: tuple
    width: float = 0.5
    color: tuple = (1.0, 0.9, 0.75)
    density: float = 0.1
    anisotropy: float = 0.4
    pool: float = 0.4
    overshoot: float = 0.25
    reach: float = 100.0
    group = "additive"

    def __post_init__(self):
        for name in ("start", "end"):
            object.__setattr__(self, name, validate.vector3(name, getattr(self, name)))
        if np.linalg.norm(np.subtract(self.end, self.start)) < 1e-6:
            raise ParameterError(f"start={self.start} and end={self.end} coincide; the beam needs a direction")
        validate.scalar("width", self.width, low=0.0, low_open=True)
        object.__setattr__(self, "color", validate.rgb("color", self.color))
        validate.scalar("density", self.density, low=0.0)
        validate.scalar("anisotropy", self.anisotropy, low=-0.99, high=0.99)
        validate.scalar("pool", self.pool, low=0.0)
        validate.scalar("overshoot", self.overshoot, low=0.0)
        validate.scalar("reach", self.reach, low=0.0, low_open=True)

    def values(self) -> np.ndarray:
        axis = np.subtract(self.end, self.start)
        length = float(np.linalg.norm(axis))
        return np.asarray(
            (
                *self.start,
                *(axis / length),
                length * (1.0 + self.overshoot),
                self.width,
                *self.color,
                self.density,
                self.anisotropy,
                self.pool,
                self.reach,
            ),
            np.float32,
        )

    def draw(self, raster, cam, scale: float, fps: float) -> None:
        if "shaft" not in raster.extras:
            raster.extras["shaft"] = ShaftBuffers(raster.width, raster.height)
        buffers, values = raster.extras["shaft"], self.values()
        if raster.floor_drawn:  # this frame's floor: its albedo where it is what the pixel shows
            floor = raster.extras["floor"]
            scatter_and_compose(
                raster.hdr, buffers, floor.albedo, floor.traced, raster.depth, cam, values, raster.depth_test, True
            )
        else:  # nothing to light: one-pixel stand-ins for the absent albedo and depths, unread
            scatter_and_compose(
                raster.hdr, buffers, NO_ALBEDO, NO_TRACE, raster.depth, cam, values, raster.depth_test, False
            )


@ti.data_oriented
class ShaftBuffers:
    """At 1 / BLOCK of the frame's sides: the scattered light and the patch's light (its gaussian, before
    the colour and the floor's albedo) at each block's centre; per row of blocks the first and last
    column the beam reaches (order-free atomic min and max: the same on every run), so the
    full-size pass skips the rest (a diagonal beam crosses each row in a short stretch)."""

    def __init__(self, width: int, height: int):
        size = (-(-width // BLOCK), -(-height // BLOCK))
        self.half = ti.Vector.field(4, ti.f32, size)  # the scattered light (rgb) and the patch's, together
        self.first = ti.field(ti.i32, size[1])
        self.last = ti.field(ti.i32, size[1])


@ti.func
def erf(x):
    """The error function (Abramowitz and Stegun 7.1.26, |error| < 1.5e-7)."""
    s = ti.math.sign(x)
    a = ti.abs(x)
    t = 1.0 / (1.0 + 0.3275911 * a)
    poly = t * (0.254829592 + t * (-0.284496736 + t * (1.421413741 + t * (-1.453152027 + t * 1.061405429))))
    return s * (1.0 - poly * ti.exp(-a * a))


@ti.func
def _in_scatter(cam: ti.template(), values: ti.template(), x, y, z_surface):
    """The light scattered towards the camera along the ray through pixel position (x, y), up to
    depth z_surface (FAR: none; see the module docstring)."""
    start = ti.Vector([values[0], values[1], values[2]])
    axis = ti.Vector([values[3], values[4], values[5]])
    length, w = values[6], values[7]
    light = ti.Vector([values[8], values[9], values[10]])
    density, g, reach = values[11], values[12], values[14]
    q = ti.Vector([cam[0], cam[1], cam[2]]) - start
    qa = vec3.dot(q, axis)
    u = pixel_ray(cam, x, y)
    t_end = reach
    if z_surface < FAR:
        t_end = z_surface / ti.max(u[0] * cam[9] + u[1] * cam[10] + u[2] * cam[11], 1e-6)
    # the ray's stretch whose foot on the axis lies in [0, length]: s(t) = qa + t ua
    ua = vec3.dot(u, axis)
    t0, t1 = 0.0, t_end
    if ti.abs(ua) > 1e-6:
        ta, tb = -qa / ua, (length - qa) / ua
        t0 = ti.max(t0, ti.min(ta, tb))
        t1 = ti.min(t1, ti.max(ta, tb))
    elif qa < 0.0 or qa > length:
        t1 = t0
    a = ti.max(1.0 - ua * ua, 1e-6)
    b = vec3.dot(q, u) - qa * ua
    c = vec3.dot(q, q) - qa * qa
    closest = ti.max(c - b * b / a, 0.0)  # the ray's nearest squared distance to the axis line
    added = ti.Vector([0.0, 0.0, 0.0])
    if t1 > t0 and closest < CUTOFF * w * w:  # farther out the beam adds below exp(-CUTOFF / 2)
        scale = ti.sqrt(2.0 * a) * w
        span = erf((a * t1 + b) / scale) - erf((a * t0 + b) / scale)
        integral = ti.exp(-closest / (2.0 * w * w)) * ti.sqrt(math.pi / 2.0) * (w / ti.sqrt(a)) * span
        base = 1.0 + g * g + 2.0 * g * ua  # cos theta = -u . a
        phase = (1.0 - g * g) / (4.0 * math.pi * base * ti.sqrt(base))
        added = light * density * phase * integral
    return added


@ti.kernel
def scatter_and_compose(
    hdr: ti.template(),
    buffers: ti.template(),
    albedo: ti.types.ndarray(dtype=ti.f32, ndim=3),
    traced: ti.types.ndarray(dtype=ti.f32, ndim=3),
    depth: ti.template(),
    cam: ti.types.ndarray(),
    values: ti.types.ndarray(),
    depth_test: ti.i32,
    floored: ti.template(),
):
    """The shaft's frame in one launch: the blocks' light (_scatter_half), then onto hdr (_compose)."""
    _scatter_half(buffers, depth, cam, values, depth_test)
    _compose(hdr, buffers, albedo, traced, depth, values, floored)


@ti.func
def _scatter_half(buffers: ti.template(), depth: ti.template(), cam: ti.template(), values: ti.template(), depth_test):
    """At the centre of each BLOCK x BLOCK block: the in-scattered light up to the block's nearest surface,
    and the patch's light on that surface; and each row's span of lit blocks."""
    half, first, last = ti.static(buffers.half, buffers.first, buffers.last)
    width, height = depth.shape
    hw = half.shape[0]
    start = ti.Vector([values[0], values[1], values[2]])
    axis = ti.Vector([values[3], values[4], values[5]])
    length, w, pool = values[6], values[7], values[13]
    eye = ti.Vector([cam[0], cam[1], cam[2]])
    for b in first:
        first[b], last[b] = hw, -1
    for i, j in half:
        z = FAR
        if depth_test:
            for k in range(BLOCK * BLOCK):
                a = ti.min(BLOCK * i + k // BLOCK, width - 1)
                b = ti.min(BLOCK * j + k % BLOCK, height - 1)
                z = ti.min(z, depth[a, b])
        x, y = BLOCK * (i + 0.5), BLOCK * (j + 0.5)
        light = _in_scatter(cam, values, x, y, z)
        lit = 0.0
        if pool > 0.0 and z < FAR:
            u = pixel_ray(cam, x, y)
            p = eye + (z / ti.max(u[0] * cam[9] + u[1] * cam[10] + u[2] * cam[11], 1e-6)) * u - start
            along = vec3.dot(p, axis)
            off = p - along * axis
            if 0.0 <= along <= length and vec3.dot(off, off) < CUTOFF * w * w:
                lit = pool * ti.exp(-vec3.dot(off, off) / (2.0 * w * w))
        half[i, j] = ti.Vector([light[0], light[1], light[2], lit])
        if light.max() > 0.0 or lit > 0.0:
            ti.atomic_min(first[j], i)
            ti.atomic_max(last[j], i)


@ti.func
def _compose(
    hdr: ti.template(),
    buffers: ti.template(),
    albedo: ti.template(),
    traced: ti.template(),
    depth: ti.template(),
    values: ti.template(),
    floored: ti.template(),
):
    """hdr += the blocks' scattered light, and their patch light times the beam's colour and the
    floor's albedo, interpolated bilinearly, on each pixel within the spans of the two block rows it
    lies between (a block's light reaches the pixels within one block of it); the others are
    skipped."""
    half, first, last = ti.static(buffers.half, buffers.first, buffers.last)
    light = ti.Vector([values[8], values[9], values[10]])
    hw, hh = half.shape
    width, height = hdr.shape
    for i in range(width):  # a column a thread, walked along j (contiguous), as upsampled() interpolates:
        x = (i + 0.5) / BLOCK - 0.5  # the block columns it lies between are the same down the column,
        i0 = ti.cast(ti.floor(x), ti.i32)  # so each block row's mix of them is made once and carried
        fx = x - i0
        a0, a1 = ti.max(i0, 0), ti.min(i0 + 1, hw - 1)
        mixed = -1  # the block row whose mixes low and high hold
        low = ti.Vector([0.0, 0.0, 0.0, 0.0])
        high = ti.Vector([0.0, 0.0, 0.0, 0.0])
        for j in range(height):
            y = (j + 0.5) / BLOCK - 0.5
            j0 = ti.cast(ti.floor(y), ti.i32)  # the block rows it lies between
            b0, b1 = ti.max(j0, 0), ti.min(j0 + 1, hh - 1)
            if BLOCK * (ti.min(first[b0], first[b1]) - 1) <= i < BLOCK * (ti.max(last[b0], last[b1]) + 2):
                if mixed != j0:
                    low = half[a0, b0] * (1 - fx) + half[a1, b0] * fx
                    high = half[a0, b1] * (1 - fx) + half[a1, b1] * fx
                    mixed = j0
                fy = y - j0
                both = low * (1 - fy) + high * fy  # upsampled(half, i, j, BLOCK), the same sums per channel
                added, lit = ti.Vector([both[0], both[1], both[2]]), both[3]
                if ti.static(floored):
                    if lit > 0.0 and depth[i, j] < FAR and traced[floor_trace.DEPTH, i, j] == depth[i, j]:  # floor
                        added += lit * light * ti.Vector([albedo[0, i, j], albedo[1, i, j], albedo[2, i, j]])
                hdr[i, j] = hdr[i, j] + added  # no +=: Taichi would make it an atomic add
