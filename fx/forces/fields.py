"""Force fields: walls, spheres and attractors that act by position (kind 2 of docs/design.md's Forces)."""

from __future__ import annotations

import math

import taichi as ti

from fx import validate, vec3
from fx.forces.base import Force, Rates, max_inv_mass

# Below this distance from a sphere's centre the outward normal is undefined; push along +y.
_MIN_RADIUS = 1e-9  # m


class Penalty(Force):
    """Base of penalty contacts: a spring-dashpot that acts only while a particle is inside.

        f = (-k d - c (v . n)) n  [N]   when d < 0, else 0

    d (m) is the signed distance outside the obstacle, n its outward unit normal. The dashpot acts
    both ways while in contact, so a linear contact has the analytic restitution
    e = exp(-zeta pi / sqrt(1 - zeta^2)), zeta = c / (2 sqrt(k m)); contact time pi sqrt(m / k).
    stiffness: N/m, k > 0; damping: kg/s, c >= 0. Rates: omega^2 = k/m, gamma = c/m.
    Values: k, c, then the obstacle's own.
    """

    abstract = True

    def __init__(self, stiffness, damping):
        self.stiffness = validate.scalar("stiffness", stiffness, low=0.0, low_open=True)
        self.damping = validate.scalar("damping", damping, low=0.0)

    def values(self) -> tuple:
        return (self.stiffness, self.damping)

    @ti.func
    def contact(self, p, d, n, v):
        """The contact force (N) at signed distance d (m), outward unit normal n and velocity v (m/s)
        relative to the obstacle: contact_force while d < 0, else 0."""
        f = ti.Vector([0.0, 0.0, 0.0])
        if d < 0.0:
            f = self.contact_force(p, d, n, v)
        return f

    @ti.func
    def contact_force(self, p, d, n, v):
        """(-k d - c v . n) n  [N], for a caller that has tested d < 0 itself (its own test decides
        how the compiler arranges the arithmetic, and with it the rounding)."""
        return (-p.s(0) * d - p.s(1) * vec3.dot(v, n)) * n

    def rates(self, particles) -> Rates:
        inv_m = max_inv_mass(particles)
        return Rates(omega=math.sqrt(self.stiffness * inv_m), gamma=self.damping * inv_m)


@ti.data_oriented
class PlaneWall(Penalty):
    """A penalty wall: the half-space behind the plane through `point` with normal `normal`.

    point: (3,) m; normal: (3,) the side particles stay on (normalised here). d = (x - p) . n.
    friction: kg/s, viscous friction on the tangential velocity while in contact,
    f_t = -friction (v - (v . n) n), so things that land slide to rest. Rates add friction/m.
    Values: k, c, point (3), normal (3), friction.
    """

    def __init__(self, point=(0.0, 0.0, 0.0), normal=(0.0, 1.0, 0.0), stiffness=1e4, damping=0.0, friction=0.0):
        super().__init__(stiffness, damping)
        self.point = validate.vector3("point", point)
        self.normal = validate.unit_vector3("normal", normal)
        self.friction = validate.scalar("friction", friction, low=0.0)

    def values(self) -> tuple:
        return (*super().values(), *self.point, *self.normal, self.friction)

    @ti.func
    def force(self, p, i, x, v, t):
        n = p.v3(5)
        d = vec3.dot(x - p.v3(2), n)
        f = self.contact(p, d, n, v)
        friction = p.s(8)
        if friction > 0.0:
            if d < 0.0:
                f -= friction * (v - vec3.dot(v, n) * n)
        return f

    def rates(self, particles) -> Rates:
        rates = super().rates(particles)
        return Rates(rates.omega, rates.gamma + self.friction * max_inv_mass(particles))


@ti.data_oriented
class SpherePenalty(Penalty):
    """A penalty sphere: keeps particles outside a ball (inside=False) or inside a shell (inside=True).

    center: (3,) m; radius: m > 0. Outside: d = |x - c| - R, n = (x - c)/|x - c|;
    inside: d = R - |x - c|, n = -(x - c)/|x - c|. At the centre itself n falls back to +y.
    Values: k, c, center (3), R.
    """

    def __init__(self, center=(0.0, 0.0, 0.0), radius=1.0, stiffness=1e4, damping=0.0, inside=False):
        super().__init__(stiffness, damping)
        self.center = validate.vector3("center", center)
        self.radius = validate.scalar("radius", radius, low=0.0, low_open=True)
        self.inside = validate.flag("inside", inside)

    def values(self) -> tuple:
        return (*super().values(), *self.center, self.radius)

    def structure(self) -> tuple:
        return (*super().structure(), self.inside)

    @ti.func
    def force(self, p, i, x, v, t):
        r = x - p.v3(2)
        dist = vec3.norm(r)
        n = ti.Vector([0.0, 1.0, 0.0])
        if dist > _MIN_RADIUS:
            n = r / dist
        d = dist - p.s(5)
        if ti.static(self.inside):
            d, n = -d, -n
        return self.contact(p, d, n, v)


@ti.data_oriented
class MovingSphere(Penalty):
    """A penalty sphere that moves: it keeps particles outside a ball whose centre moves at a
    constant velocity through each frame,

        c(t) = c0 + (t - t0) u,   f = (-k d - c (v - u) . n) n  [N]   while d = |x - c(t)| - R < 0

    with n = (x - c(t)) / |x - c(t)|, and no force within 1e-9 m of the centre (n is undefined there).
    radius: m, R > 0; stiffness: N/m, k > 0; damping: kg/s, c >= 0 (on the velocity relative to the
    sphere); center: (3,) m, c0; velocity: (3,) m/s, u; start_time: s, t0.
    move(center, velocity, start_time) sets c0, u and t0 (values: the kernel is not rebuilt).
    Call it each frame with the centre at the frame's start and the velocity that reaches the next
    one, and the sphere moves smoothly through the substeps instead of jumping once a frame.
    Rates: omega^2 = k/m, gamma = c/m. Values: k, c, R, c0 (3), u (3), t0.
    """

    def __init__(
        self, radius, stiffness=1e4, damping=0.0, center=(0.0, 0.0, 0.0), velocity=(0.0, 0.0, 0.0), start_time=0.0
    ):
        super().__init__(stiffness, damping)
        self.radius = validate.scalar("radius", radius, low=0.0, low_open=True)
        self.move(center, velocity, start_time)

    def move(self, center, velocity=(0.0, 0.0, 0.0), start_time=0.0) -> None:
        """Centre c0 (m) at start_time t0 (s), moving at velocity u (m/s) from then on."""
        self.center = validate.vector3("center", center)
        self.velocity = validate.vector3("velocity", velocity)
        self.start_time = validate.scalar("start_time", start_time)

    def values(self) -> tuple:
        return (*super().values(), self.radius, *self.center, *self.velocity, self.start_time)

    @ti.func
    def center_at(self, p, t):
        """c(t) = c0 + (t - t0) u, m."""
        return p.v3(3) + (t - p.s(9)) * p.v3(6)

    @ti.func
    def force(self, p, i, x, v, t):
        r = x - self.center_at(p, t)
        dist = vec3.norm(r)
        f = ti.Vector([0.0, 0.0, 0.0])
        radius = p.s(2)
        if dist < radius and dist > _MIN_RADIUS:  # d < 0, as its own test (the hair preset's bits)
            f = self.contact_force(p, dist - radius, r / dist, v - p.v3(6))
        return f


@ti.data_oriented
class Attractor(Force):
    """A softened point attractor: a = G (c - x) / (|c - x|^2 + eps^2)^(3/2)  [m/s^2].

    center: (3,) m; strength: G in m^3/s^2 (negative repels); softening: eps in m, >= 1e-6, which keeps
    the pull finite at the centre. Rates: omega^2 = 2 |G| / eps^3 (the largest gradient, at r = 0,
    is |G| / eps^3; doubled for margin). Values: center (3), G, eps^2.
    """

    def __init__(self, center=(0.0, 0.0, 0.0), strength=1.0, softening=0.1):
        self.center = validate.vector3("center", center)
        self.strength = validate.scalar("strength", strength)
        self.softening = validate.scalar("softening", softening, low=1e-6)

    def values(self) -> tuple:
        return (*self.center, self.strength, self.softening**2)

    @ti.func
    def accel(self, p, i, x, v, t):
        r = p.v3(0) - x
        s = vec3.dot(r, r) + p.s(4)
        return p.s(3) * r / (s * ti.sqrt(s))

    def rates(self, particles) -> Rates:
        return Rates(omega=math.sqrt(2.0 * abs(self.strength) / self.softening**3))
