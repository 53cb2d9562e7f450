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
scatters forward, so the shaft glows brighter looking into the light). Where the beam meets an
floor it lights it: `pool` x color x albedo x exp(-d^2 / (2 width^2)) at the floor point, albedo the
floor's there (render.Floor records it).
erf: Abramowitz and Stegun 7.1.26 (error below 1.5e-7).
"""

import dataclasses
import math

import numpy as np
import taichi as ti

from fx import validate
from fx.errors import ParameterError
from render.raster import FAR, pixel_ray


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
    reflected = False  # a traced layer: not drawn again in a wet floor

    def __post_init__(self):
        for name in ("start", "end"):
            object.__setattr__(self, name, validate.vector3(name, getattr(self, name)))
        if np.linalg.norm(np.subtract(self.end, self.start)) < 1e-6:
            raise ParameterError(f"start={self.start} and end={self.end} coincide; the beam needs a direction")
        validate.scalar("width", self.width, low=0.0, low_open=True)
        object.__setattr__(self, "color", validate.vector3("color", self.color))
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
        _scatter(raster.hdr, raster.depth, raster.albedo, cam, self.values(), raster.depth_test)


@ti.func
def erf(x):
    """The error function (Abramowitz and Stegun 7.1.26, |error| < 1.5e-7)."""
    s = ti.math.sign(x)
    a = ti.abs(x)
    t = 1.0 / (1.0 + 0.3275911 * a)
    poly = t * (0.254829592 + t * (-0.284496736 + t * (1.421413741 + t * (-1.453152027 + t * 1.061405429))))
    return s * (1.0 - poly * ti.exp(-a * a))


@ti.kernel
def _scatter(
    hdr: ti.template(),
    depth: ti.template(),
    albedo: ti.template(),
    cam: ti.types.ndarray(),
    values: ti.types.ndarray(),
    depth_test: ti.i32,
):
    """Each pixel's in-scattered light, and the lit patch on the surface it sees (module docstring)."""
    start = ti.Vector([values[0], values[1], values[2]])
    axis = ti.Vector([values[3], values[4], values[5]])
    length, w = values[6], values[7]
    light = ti.Vector([values[8], values[9], values[10]])
    density, g, pool, reach = values[11], values[12], values[13], values[14]
    eye = ti.Vector([cam[0], cam[1], cam[2]])
    forward = ti.Vector([cam[9], cam[10], cam[11]])
    q = eye - start
    qa = q.dot(axis)
    for i, j in hdr:
        u = pixel_ray(cam, i + 0.5, j + 0.5)
        t_end = reach
        surface = depth_test and depth[i, j] < FAR
        if surface:
            t_end = depth[i, j] / ti.max(u.dot(forward), 1e-6)
        # the ray's stretch whose foot on the axis lies in [0, length]: s(t) = qa + t ua
        ua = u.dot(axis)
        t0, t1 = 0.0, t_end
        if ti.abs(ua) > 1e-6:
            ta, tb = -qa / ua, (length - qa) / ua
            t0 = ti.max(t0, ti.min(ta, tb))
            t1 = ti.min(t1, ti.max(ta, tb))
        elif qa < 0.0 or qa > length:
            t1 = t0
        a = ti.max(1.0 - ua * ua, 1e-6)
        b = q.dot(u) - qa * ua
        c = q.dot(q) - qa * qa
        added = ti.Vector([0.0, 0.0, 0.0])
        if t1 > t0:
            scale = ti.sqrt(2.0 * a) * w
            span = erf((a * t1 + b) / scale) - erf((a * t0 + b) / scale)
            closest = ti.max(c - b * b / a, 0.0)
            integral = ti.exp(-closest / (2.0 * w * w)) * ti.sqrt(math.pi / 2.0) * (w / ti.sqrt(a)) * span
            cos = -ua
            phase = (1.0 - g * g) / (4.0 * math.pi * (1.0 + g * g - 2.0 * g * cos) ** 1.5)
            added += light * density * phase * integral
        if surface and pool > 0.0:
            x = eye + t_end * u
            along = (x - start).dot(axis)
            if 0.0 <= along <= length:
                off = (x - start) - along * axis
                added += pool * light * albedo[i, j] * ti.exp(-off.dot(off) / (2.0 * w * w))
        hdr[i, j] += added
