"""Looks: per-particle colour and size that a scene recomputes every frame (state: the pools'
color and size columns; the looks themselves are parameters).

Each look is a frame hook: `look(scene)` after the frame's emission, so it sees the new particles.

    LifeLook  colour, brightness, flicker and size over each particle's life
    BeamLight brightness by distance to a light shaft's axis
"""

import numpy as np
import taichi as ti

from fx import validate
from fx.errors import ParameterError
from fx.rng import uniform


def _needs(pool, columns, what: str) -> None:
    missing = [c for c in columns if c not in pool.columns]
    if missing:
        raise ParameterError(
            f"{what} needs the pool's {' and '.join(missing)} column{'s' if len(missing) > 1 else ''}"
            f" (Particles(..., columns=[{', '.join(map(repr, columns))}])); it has: "
            f"{', '.join(pool.columns) or 'none'}"
        )


@ti.data_oriented
class LifeLook:
    """Colour over life: color = tint * color(u) * brightness(u) * (1 - flicker * noise), each
    frame, with u = age / life in [0, 1].

    brightness: piecewise-linear keys ((u, value), ...); color: piecewise-linear linear-RGB keys
    ((u, (r, g, b)), ...), white if not given; flicker: the depth of a per-particle, per-frame hash
    noise in [0, 1) (sparks twinkle; the same on every run); size: piecewise-linear keys
    ((u, factor), ...) for size = birth_size * factor (needs the size and birth_size columns).
    Needs the pool's tint and color columns.
    """

    def __init__(self, pool, brightness=((0.0, 1.0), (1.0, 0.0)), flicker=0.0, seed=0, color=None, size=None):
        _needs(pool, ("tint", "color"), "LifeLook")
        if size is not None:
            _needs(pool, ("size", "birth_size"), "size over life")
        self.pool = pool
        self.size_keys = tuple((float(u), float(v)) for u, v in sorted(size or ()))
        self.keys = tuple((float(u), float(v)) for u, v in sorted(brightness))
        self.color_keys = tuple((float(u), tuple(float(c) for c in rgb)) for u, rgb in sorted(color or ()))
        self.flicker = validate.scalar("flicker", flicker, low=0.0, high=1.0)
        self.seed = validate.seed("seed", seed) & 0x7FFFFFFF  # a kernel literal must fit an i32

    @ti.func
    def ramp(self, keys: ti.template(), u):
        """A piecewise-linear ramp of scalar keys ((u, value), ...) at u, held beyond its ends."""
        value = keys[0][1]
        for k in ti.static(range(len(keys) - 1)):
            u0, v0 = keys[k]
            u1, v1 = keys[k + 1]
            if u >= u0:
                value = v0 + (v1 - v0) * ti.min((u - u0) / ti.max(u1 - u0, 1e-9), 1.0)
        return value

    @ti.func
    def color_at(self, u):
        value = ti.Vector([1.0, 1.0, 1.0])
        if ti.static(len(self.color_keys) > 0):
            value = ti.Vector(self.color_keys[0][1])
            for k in ti.static(range(len(self.color_keys) - 1)):
                u0, c0 = self.color_keys[k]
                u1, c1 = self.color_keys[k + 1]
                if u >= u0:
                    w = ti.min((u - u0) / ti.max(u1 - u0, 1e-9), 1.0)
                    value = ti.Vector(c0) * (1.0 - w) + ti.Vector(c1) * w
        return value

    @ti.kernel
    def _apply(self, frame: ti.i32):
        p = self.pool
        ti.loop_config(serialize=p.serial)
        for i in range(p.capacity):
            if p.alive[i]:
                u = ti.min(p.age[i] / p.life[i], 1.0)
                b = self.ramp(self.keys, u)
                if ti.static(self.flicker > 0.0):
                    b *= 1.0 - self.flicker * _frame_noise(self.seed, p.id[i], frame)
                p.color[i] = p.tint[i] * self.color_at(u) * b
                if ti.static(len(self.size_keys) > 0):
                    p.size[i] = p.birth_size[i] * self.ramp(self.size_keys, u)

    def apply(self, frame: int) -> None:
        """Recolour the pool's live particles for this frame number (the flicker's noise)."""
        self._apply(frame)

    def __call__(self, scene) -> None:
        self._apply(scene.frame)


@ti.func
def _frame_noise(seed, particle_id, frame):
    return uniform(ti.cast(seed, ti.u32) ^ (ti.cast(frame, ti.u32) * ti.u32(2654435761)), particle_id, 3)


@ti.data_oriented
class BeamLight:
    """Light from a shaft: color *= ambient + brightness * exp(-d^2 / (2 w^2)), with d (m) a
    particle's distance to the axis from `start` towards `end` (m) and w (m) the beam's gaussian
    half-width. Apply it after the pool's other looks (it multiplies what they wrote)."""

    def __init__(self, pool, start, end, width, brightness, ambient):
        _needs(pool, ("color",), "BeamLight")
        self.pool = pool
        self.start = validate.vector3("start", start)
        axis = np.subtract(validate.vector3("end", end), self.start)
        if np.linalg.norm(axis) < 1e-9:
            raise ParameterError(f"end={end!r} is the start; a beam needs two different points")
        self.axis = tuple((axis / np.linalg.norm(axis)).tolist())
        self.width = validate.scalar("width", width, low=0.0, low_open=True)
        self.brightness = validate.scalar("brightness", brightness, low=0.0)
        self.ambient = validate.scalar("ambient", ambient, low=0.0)

    @ti.kernel
    def apply(self):
        p = self.pool
        for i in range(p.capacity):
            if p.alive[i]:
                r = p.pos[i] - ti.Vector(self.start)
                along = r.dot(ti.Vector(self.axis))
                d2 = r.dot(r) - along * along
                light = self.ambient + self.brightness * ti.exp(-d2 / (2.0 * self.width * self.width))
                p.color[i] *= light

    def __call__(self, scene) -> None:
        self.apply()
