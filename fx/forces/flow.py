"""Flow fields: particles dragged toward a moving air velocity u(x, t) (kind 2 of docs/design.md's Forces).

    a = k (u(x, t) - v)  [m/s^2]

k (1/s) is the coupling: large k makes a tracer that follows the flow, small k a heavy mote
that lags it. Each field implements @ti.func velocity(self, x, t) -> vec3 in m/s.
"""

from __future__ import annotations

import math

import numpy as np
import taichi as ti

from fx import validate, vec3
from fx.errors import ParameterError
from fx.forces.base import Force, Rates
from fx.rng import uniform_np


class FlowField(Force):
    """Base of flow fields: a = k (u(x, t) - v), k the coupling in 1/s (> 0).
    Rates: gamma = k, omega^2 = k |grad u|.

    gradient_bound: 1/s, an upper bound on |grad u| over space and time, set by each field.
    Values: k, then the field's own (its velocity(p, x, t) reads them from index 1).
    """

    abstract = True
    gradient_bound = 0.0

    def __init__(self, coupling):
        self.coupling = validate.scalar("coupling", coupling, low=0.0, low_open=True)

    def values(self) -> tuple:
        return (self.coupling,)

    @ti.func
    def accel(self, p, i, x, v, t):
        return p.s(0) * (self.velocity(p, x, t) - v)

    def rates(self, particles) -> Rates:
        return Rates(omega=math.sqrt(self.coupling * self.gradient_bound), gamma=self.coupling)


@ti.data_oriented
class Vortex(FlowField):
    """A rigid vortex: u(x) = W a x (x - c)  [m/s], rotation at W rad/s about the axis a through c.

    center: (3,) m; axis: (3,) unit direction (normalised here); angular_velocity: rad/s, W
    (positive is counter-clockwise looking down the axis); coupling: 1/s, k.
    Values: k, center (3), axis (3), W.
    """

    def __init__(self, center=(0.0, 0.0, 0.0), axis=(0.0, 1.0, 0.0), angular_velocity=2 * math.pi, coupling=1.0):
        super().__init__(coupling)
        self.center = validate.vector3("center", center)
        self.axis = validate.unit_vector3("axis", axis)
        self.angular_velocity = validate.scalar("angular_velocity", angular_velocity)
        self.gradient_bound = abs(self.angular_velocity)

    def values(self) -> tuple:
        return (*super().values(), *self.center, *self.axis, self.angular_velocity)

    @ti.func
    def velocity(self, p, x, t):
        return p.s(7) * vec3.cross(p.v3(4), x - p.v3(1))


@ti.data_oriented
class CurlNoise(FlowField):
    """Divergence-free turbulence: the curl of a random-Fourier vector potential  [m/s].

        u(x, t) = A sqrt(3/M) sum_m (khat_m x b_m) cos(k_m . x + phi_m + w_m t)

    M modes with |k_m| = 2 pi / scale, random directions khat_m and b_m (unit, uniform on the
    sphere) and phases phi_m, all from fx.rng with `seed`. Each term is the curl of
    (b_m / |k_m|) sin(...), so div u = 0 exactly and motes swirl without bunching up; the RMS
    speed is A (each term has mean square 1/3 of A^2 sqrt(3/M)^2 M).
    amplitude: m/s, A >= 0; scale: m, the eddy size (> 0); evolution: rad/s, how fast each mode's
    phase drifts (w_m is drawn in [0.5, 1.5] x evolution; 0 = a frozen field); modes: M >= 1;
    coupling: 1/s, k. Values: k, then per mode k_m (3), A sqrt(3/M) khat_m x b_m (3), phi_m, w_m.
    """

    def __init__(self, amplitude=1.0, scale=1.0, coupling=1.0, evolution=0.0, modes=16, seed=0):
        super().__init__(coupling)
        self.amplitude = validate.scalar("amplitude", amplitude, low=0.0)
        self.scale = validate.scalar("scale", scale, low=0.0, low_open=True)
        self.evolution = validate.scalar("evolution", evolution)
        self.modes = validate.integer("modes", modes, low=1)
        self.seed = validate.seed("seed", seed)
        wavenumber = 2.0 * math.pi / self.scale
        index = np.arange(self.modes)
        khat = _unit_vectors(self.seed, index, stream=0)
        b = _unit_vectors(self.seed, index, stream=2)
        gain = self.amplitude * math.sqrt(3.0 / self.modes)
        wavevectors = wavenumber * khat
        directions = gain * np.cross(khat, b)
        phases = 2.0 * math.pi * uniform_np(self.seed, index, 4)
        speeds = self.evolution * (0.5 + uniform_np(self.seed, index, 5))
        self._modes = np.concatenate([wavevectors, directions, phases[:, None], speeds[:, None]], axis=1)
        # |grad u| <= sum over modes of |k| |khat x b| gain
        self.gradient_bound = wavenumber * float(np.linalg.norm(directions, axis=1).sum())

    def values(self) -> tuple:
        return (*super().values(), *self._modes.ravel().tolist())

    def structure(self) -> tuple:
        return (*super().structure(), self.modes)

    @ti.func
    def velocity(self, p, x, t):
        u = ti.Vector([0.0, 0.0, 0.0])
        for m in range(self.modes):  # a loop at run time, not unrolled: one short compile for any M
            base = 1 + 8 * m
            arg = vec3.dot(p.v3(base), x) + p.s(base + 6) + p.s(base + 7) * t
            u += p.v3(base + 3) * ti.cos(arg)
        return u


def _unit_vectors(seed, index, stream):
    """Uniform directions on the unit sphere (Archimedes: z uniform in [-1, 1], azimuth uniform)."""
    z = 2.0 * uniform_np(seed, index, stream) - 1.0
    azimuth = 2.0 * math.pi * uniform_np(seed, index, stream + 1)
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    return np.stack([r * np.cos(azimuth), r * np.sin(azimuth), z], axis=1)


@ti.data_oriented
class Advect(Force):
    """Massless tracers: every particle moves with the flow, x' = u(x, t)  [m/s].

    Not a force but a change of the equation of motion: the integrators step x' = u(x, t)
    instead of x' = v, and each particle's velocity is set to u at its new position (so streaks
    and motion blur see it). Other forces are then ignored. At most one per scene.
    Rates: omega = |grad u| (a rigid vortex has the eigenvalues +-i W), so explicit Euler and
    symplectic Euler (which is Euler here) have no stable step on a vortex; RK4 needs h W < 2.83.
    """

    advects = True

    def __init__(self, field: FlowField):
        if not isinstance(field, FlowField):
            raise ParameterError(f"field={field!r} is not allowed; use a flow field such as fx.Vortex or fx.CurlNoise")
        self.field = field

    def values(self) -> tuple:
        return self.field.values()

    def structure(self) -> tuple:
        return (type(self), self.field.structure())

    @ti.func
    def velocity(self, p, x, t):
        return self.field.velocity(p, x, t)

    def rates(self, particles) -> Rates:
        return Rates(omega=self.field.gradient_bound)
