"""Looks: per-particle colour and size that a scene recomputes every frame (state: the pools'
color and size columns; the looks themselves are parameters).

Each look is a frame hook: `look(scene)` after the frame's emission, so it sees the new particles.

    LifeLook  colour, brightness, flicker and size over each particle's life
    BeamLight brightness by distance to a light shaft's axis
"""

import numpy as np
import taichi as ti

from fx import validate, vec3
from fx.arena import ValueView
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


class LifeLook:
    """Colour over life: color = tint' * color(u) * brightness(u) * (1 - flicker * noise), each
    frame, with u = age / life in [0, 1] and tint' = w(u) tint + (1 - w(u)) (parameters; the
    kernel is shared by every look of the same arena, its numbers and numbers of keys are
    run-time values).

    brightness: piecewise-linear keys ((u, value), ...); color: piecewise-linear linear-RGB keys
    ((u, (r, g, b)), ...), white if not given; flicker: the depth of a per-particle, per-frame hash
    noise in [0, 1) (sparks twinkle; the same on every run); size: piecewise-linear keys
    ((u, factor), ...) for size = birth_size * factor (needs the size and birth_size columns);
    tint: piecewise-linear keys ((u, w), ...) of the tint's weight w(u), how much of the particle's
    own tint it shows (1: all, 0: white, so the colour keys alone; e.g. smoke lit by its burst's
    colour, then grey), w = 1 if not given. Needs the pool's tint and color columns.
    """

    def __init__(
        self, pool, brightness=((0.0, 1.0), (1.0, 0.0)), flicker=0.0, seed=0, color=None, size=None, tint=None
    ):
        _needs(pool, ("tint", "color"), "LifeLook")
        if size is not None:
            _needs(pool, ("size", "birth_size"), "size over life")
        self.pool = pool
        self.size_keys = tuple((float(u), float(v)) for u, v in sorted(size or ()))
        self.keys = tuple((float(u), float(v)) for u, v in sorted(brightness))
        self.color_keys = tuple((float(u), tuple(float(c) for c in rgb)) for u, rgb in sorted(color or ()))
        self.tint_keys = tuple((float(u), float(w)) for u, w in sorted(tint or ()))
        if not self.keys:
            raise ParameterError("brightness=() is not allowed; give at least one key (u, value)")
        self.flicker = validate.scalar("flicker", flicker, low=0.0, high=1.0)
        self.seed = validate.seed("seed", seed) & 0x7FFFFFFF  # a kernel argument must fit an i32
        # one kernel for every look of the arena, sized or not: whether a look sizes is a run-time number
        self._kernel = _shared(_LifeLookKernel, pool.arena, ("size" in pool.columns and "birth_size" in pool.columns,))

    def values(self) -> list:
        """flicker, the numbers of brightness segments, size keys (0: no size over life), colour keys
        and tint keys, then per brightness segment (u0, v0, v1 - v0, max(u1 - u0, 1e-9)) and the
        first key's value, the same for the size keys and the tint keys, then per colour key (u, r,
        g, b, max(u_next - u, 1e-9)); the differences are taken here in float64, before they become
        kernel values."""
        colors = [(u, *rgb, max(nxt[0] - u, 1e-9)) for (u, rgb), nxt in zip(self.color_keys, self.color_keys[1:])]
        if self.color_keys:
            colors.append((self.color_keys[-1][0], *self.color_keys[-1][1], 1.0))
        return [
            self.flicker,
            len(self.keys) - 1,
            len(self.size_keys),
            len(self.color_keys),
            len(self.tint_keys),
            *_ramp_values(self.keys),
            *_ramp_values(self.size_keys),
            *_ramp_values(self.tint_keys),
            *[value for key in colors for value in key],
        ]

    def apply(self, frame: int) -> None:
        """Recolour the pool's live particles for this frame number (the flicker's noise)."""
        pool = self.pool
        self._kernel.apply(pool.base, pool.capacity, frame, self.seed, pool.serial, pool.arena.staged(self.values()))

    def __call__(self, scene) -> None:
        self.apply(scene.frame)


def _ramp_values(keys) -> list:
    out = []
    for (u0, v0), (u1, v1) in zip(keys, keys[1:]):
        out += [u0, v0, v1 - v0, max(u1 - u0, 1e-9)]
    return out + ([keys[0][1]] if keys else [])


_KERNELS: dict = {}  # (kind, arena, shape) -> the kernel object of that shape


def _shared(kind, arena, shape):
    """One kernel object per kind, arena and shape: its kernels compile once for all of them."""
    key = (kind, id(arena), shape)
    if key not in _KERNELS:
        _KERNELS[key] = kind(arena, *shape)
    return _KERNELS[key]


@ti.data_oriented
class _LifeLookKernel:
    """LifeLook's kernel, one per arena (and whether it sizes): the numbers of keys are run-time
    values like the keys themselves (see LifeLook.values), so every look of an arena shares it."""

    HEADER = 5  # flicker, brightness segments, size keys, colour keys, tint keys

    def __init__(self, arena, sizable: bool):
        """sizable: the arena has the size and birth_size columns (the kernel may write sizes)."""
        self.arena, self.table, self.sizable = arena, arena.values, sizable

    @ti.func
    def ramp(self, at, segments, u):
        """A piecewise-linear ramp at u, held beyond its ends, from the segments at `at` in the table."""
        value = self.table[at + 4 * segments]  # the first key's value
        for k in range(segments):
            o = at + 4 * k
            if u >= self.table[o]:
                value = self.table[o + 1] + self.table[o + 2] * ti.min((u - self.table[o]) / self.table[o + 3], 1.0)
        return value

    @ti.func
    def color_at(self, at, keys, u):
        """The colour ramp (keys of 5 numbers from `at`) at u; white without keys."""
        value = ti.Vector([1.0, 1.0, 1.0])
        if keys > 0:
            value = ti.Vector([self.table[at + 1], self.table[at + 2], self.table[at + 3]])
            for k in range(keys - 1):
                o, n = at + 5 * k, at + 5 * (k + 1)
                if u >= self.table[o]:
                    w = ti.min((u - self.table[o]) / self.table[o + 4], 1.0)
                    c0 = ti.Vector([self.table[o + 1], self.table[o + 2], self.table[o + 3]])
                    c1 = ti.Vector([self.table[n + 1], self.table[n + 2], self.table[n + 3]])
                    value = c0 * (1.0 - w) + c1 * w
        return value

    @ti.kernel
    def apply(
        self, base: ti.i32, n: ti.i32, frame: ti.i32, seed: ti.i32, serial: ti.template(), values: ti.types.ndarray()
    ):
        p = self.arena
        p.copy_values(values)
        flicker = self.table[0]
        bright_segments = ti.cast(self.table[1], ti.i32)
        size_keys = ti.cast(self.table[2], ti.i32)
        color_keys = ti.cast(self.table[3], ti.i32)
        tint_keys = ti.cast(self.table[4], ti.i32)
        bright_at = self.HEADER
        size_at = bright_at + 4 * bright_segments + 1
        tint_at = size_at + (4 * size_keys - 3 if size_keys > 0 else 0)
        color_at = tint_at + (4 * tint_keys - 3 if tint_keys > 0 else 0)
        ti.loop_config(serialize=serial)
        for i in range(base, base + n):
            if p.alive[i]:
                u = ti.min(p.age[i] / p.life[i], 1.0)
                b = self.ramp(bright_at, bright_segments, u)
                if flicker > 0.0:
                    b *= 1.0 - flicker * _frame_noise(seed, p.id[i], frame)
                tint = p.tint[i]
                if tint_keys > 0:
                    w = self.ramp(tint_at, tint_keys - 1, u)
                    tint = w * tint + (1.0 - w)
                p.color[i] = tint * self.color_at(color_at, color_keys, u) * b  # one inlined colour ramp
                if ti.static(self.sizable):
                    if size_keys > 0:
                        p.size[i] = p.birth_size[i] * self.ramp(size_at, size_keys - 1, u)


@ti.func
def _frame_noise(seed, particle_id, frame):
    return uniform(ti.cast(seed, ti.u32) ^ (ti.cast(frame, ti.u32) * ti.u32(2654435761)), particle_id, 3)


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
        self._kernel = _shared(_BeamKernel, pool.arena, ())

    def values(self) -> tuple:
        """start (3), axis (3), 2 w^2, brightness, ambient."""
        return (*self.start, *self.axis, 2.0 * self.width * self.width, self.brightness, self.ambient)

    def apply(self) -> None:
        pool = self.pool
        self._kernel.apply(pool.base, pool.capacity, pool.serial, pool.arena.staged(self.values()))

    def __call__(self, scene) -> None:
        self.apply()


@ti.data_oriented
class _BeamKernel:
    def __init__(self, arena):
        self.arena, self.values = arena, ValueView(arena, 0)

    @ti.kernel
    def apply(self, base: ti.i32, n: ti.i32, serial: ti.template(), values: ti.types.ndarray()):
        p, v = self.arena, self.values
        p.copy_values(values)
        start, axis = v.v3(0), v.v3(3)
        ti.loop_config(serialize=serial)
        for i in range(base, base + n):
            if p.alive[i]:
                r = p.pos[i] - start
                along = vec3.dot(r, axis)
                d2 = vec3.dot(r, r) - along * along
                light = v.s(8) + v.s(7) * ti.exp(-d2 / v.s(6))
                p.color[i] *= light
