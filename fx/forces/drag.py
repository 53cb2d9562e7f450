"""Velocity-dependent forces: drag through still air, and wind (kind 3 of docs/design.md's Forces)."""

from __future__ import annotations

import math

import taichi as ti

from fx import validate, vec3
from fx.errors import ParameterError
from fx.forces.base import Force, Rates, max_inv_mass
from fx.quat import rotate


@ti.data_oriented
class Drag(Force):
    """Drag through still air: f = -c v - c2 |v| v  [N].

    c: kg/s, linear (Stokes) coefficient, >= 0; the velocity relaxes at rate c/m (1/s).
    quadratic: kg/m, the c2 of the quadratic (Newton) term, >= 0; for a sphere in air
        c2 = rho C_d A / 2 (rho = 1.2 kg/m^3, C_d ~ 0.47).
    Rates: gamma = (c + 2 c2 |v|max) / m, the largest eigenvalue of the drag Jacobian.
    Values: c, c2.
    """

    def __init__(self, c, quadratic=0.0):
        self.c = validate.scalar("c", c, low=0.0)
        self.quadratic = validate.scalar("quadratic", quadratic, low=0.0)

    def values(self) -> tuple:
        return (self.c, self.quadratic)

    @ti.func
    def force(self, p, i, x, v, t):
        f = -p.s(0) * v
        c2 = p.s(1)
        if c2 > 0.0:
            f -= c2 * vec3.norm(v) * v
        return f

    @property
    def affine_exact(self) -> bool:
        return self.quadratic == 0.0

    @ti.func
    def affine(self, p, i, t):
        return ti.Vector([0.0, 0.0, 0.0]), p.s(0)

    @property
    def rates_depend_on_state(self) -> bool:
        return self.quadratic > 0.0  # the quadratic term's rate grows with the speed

    def rates(self, particles) -> Rates:
        inv_m, speed = particles.rate_maxima()
        return Rates(gamma=(self.c + 2.0 * self.quadratic * speed) * inv_m)


@ti.data_oriented
class Wind(Force):
    """Pull toward the air's velocity: a = k (w(t) - v)  [m/s^2], whatever the mass.

    velocity: (3,) m/s, the mean air velocity w0.
    coupling: 1/s, k (1/k is the time a particle takes to pick up the wind), >= 0 (0: no pull).
    gust: unitless, >= 0; w(t) = w0 (1 + gust * n(t)) with the smooth, deterministic gust signal
        n(t) = (sin(2 pi f t) + 0.5 sin(2 pi 2.37 f t + 1.3)) / 1.5 in [-1, 1]
        (two incommensurate tones, so gusts do not repeat visibly).
    gust_frequency: Hz, f, > 0.
    per_particle: None, or the pool it acts on, with a coupling column: then each particle pulls
        with its own k_i = k s_i, s_i its coupling column clamped to [0, 1] (run-time data, so any
        mix of drops shares one kernel), a = k_i (w(t) - v), still affine in v: the Exponential
        integrator stays exact particle by particle (e.g. drops of many sizes, each with its own
        terminal velocity w + g / k_i).
    Rates: gamma = k (an upper bound on every k_i). Values: w0 (3), k, gust, 2 pi f.
    """

    def __init__(self, velocity, coupling=1.0, gust=0.0, gust_frequency=0.5, per_particle=None):
        self.velocity = validate.vector3("velocity", velocity)
        self.coupling = validate.scalar("coupling", coupling, low=0.0)
        self.gust = validate.scalar("gust", gust, low=0.0)
        self.gust_frequency = validate.scalar("gust_frequency", gust_frequency, low=0.0, low_open=True)
        if per_particle is not None and "coupling" not in getattr(per_particle, "columns", ()):
            have = ", ".join(getattr(per_particle, "columns", ())) or "none"
            raise ParameterError(
                f"Wind(per_particle={per_particle!r}) needs an fx.Particles pool with the coupling column;"
                f" it has: {have} (Particles(..., columns=['coupling']))"
            )
        self.per_particle = per_particle is not None  # a plain bool for ti.static

    def values(self) -> tuple:
        return (*self.velocity, self.coupling, self.gust, 2.0 * math.pi * self.gust_frequency)

    def structure(self) -> tuple:
        return (*super().structure(), self.per_particle)

    @ti.func
    def rate(self, p, i):
        """k_i in 1/s: the coupling, times the particle's share when per particle."""
        k = p.s(3)
        if ti.static(self.per_particle):
            k *= ti.min(ti.max(p.arena.coupling[i], 0.0), 1.0)
        return k

    @ti.func
    def air_velocity(self, p, t):
        w = p.v3(0)
        gust = p.s(4)
        if gust > 0.0:
            phase = p.s(5) * t
            n = (ti.sin(phase) + 0.5 * ti.sin(2.37 * phase + 1.3)) / 1.5
            w *= 1.0 + gust * n
        return w

    affine_exact = True

    @ti.func
    def accel(self, p, i, x, v, t):
        return self.rate(p, i) * (self.air_velocity(p, t) - v)

    @ti.func
    def affine(self, p, i, t):
        k = self.rate(p, i)
        return k * self.air_velocity(p, t), k

    def rates(self, particles) -> Rates:
        return Rates(gamma=self.coupling)


@ti.data_oriented
class PlateDrag(Force):
    """Drag on thin plates that depends on how they face the air (confetti flutter):

        f = -c_n (v . n) n - c_t (v - (v . n) n)  [N],   n = R(q) (0, 0, 1)

    with q the particle's orientation (the pool's orientation column, body normal +z): a flake
    falling flat meets strong drag, one falling edge-on slips through, so tumbling flakes flutter
    and drift sideways. normal: kg/s, c_n >= 0; tangential: kg/s, c_t >= 0.
    Rates: gamma = max(c_n, c_t) / m. Values: c_n, c_t.
    """

    def __init__(self, particles, normal, tangential):
        if "orientation" not in particles.columns:
            raise ParameterError(
                "PlateDrag needs the pool's orientation column (Particles(..., columns=['orientation']))"
            )
        self.normal_c = validate.scalar("normal", normal, low=0.0)
        self.tangential_c = validate.scalar("tangential", tangential, low=0.0)

    def __repr__(self) -> str:
        return f"PlateDrag(normal={self.normal_c}, tangential={self.tangential_c})"

    def values(self) -> tuple:
        return (self.normal_c, self.tangential_c)

    @ti.func
    def force(self, p, i, x, v, t):
        n = rotate(p.arena.orientation[i], ti.Vector([0.0, 0.0, 1.0]))
        vn = vec3.dot(v, n) * n
        return -p.s(0) * vn - p.s(1) * (v - vn)

    def rates(self, particles) -> Rates:
        return Rates(gamma=max(self.normal_c, self.tangential_c) * max_inv_mass(particles))
