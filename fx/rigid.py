"""Rotation for particles that tumble (confetti): orientation and angular velocity.

Each particle is a small rigid body with principal moments of inertia I = m * inertia (the
inertia per unit mass, m^2, in the body frame). State lives in the pool's optional columns:

    orientation: unit quaternion q = (w, x, y, z), body to world
    angvel:      angular velocity omega in the body frame, rad/s

One substep of h seconds (stepping, no data of its own):

    Euler's equations in the body frame, I omega' = tau - omega x (I omega), by RK4 with the
    torque tau (N m, body frame) held over the substep;
    q' = q (x) exp(h omega_mid / 2), the exact rotation for the mid-step angular velocity,
    then q' / |q'| so |q| = 1 to rounding however long it runs.

Torques are small classes like forces: values() gives their numbers, and @ti.func
torque(self, p, i, q, w, x, v, t) -> vec3 (N m, body frame) reads them through the view p.
"""

import copy

import taichi as ti

from fx import quat, validate, vec3
from fx.arena import ValueView
from fx.errors import ParameterError


def thin_plate(width: float, height: float) -> tuple:
    """Inertia per unit mass (m^2) of a thin rectangular plate in the body x-y plane, normal +z:
    (height^2 / 12, width^2 / 12, (width^2 + height^2) / 12)."""
    a = validate.scalar("width", width, low=0.0, low_open=True)
    b = validate.scalar("height", height, low=0.0, low_open=True)
    return (b * b / 12.0, a * a / 12.0, (a * a + b * b) / 12.0)


@ti.data_oriented
class ConstantTorque:
    """A constant torque tau (N m) in the body frame."""

    def __init__(self, torque):
        self.value = validate.vector3("torque", torque)

    def values(self) -> tuple:
        return self.value

    @ti.func
    def torque(self, p, i, q, w, x, v, t):
        return p.v3(0)

    def __repr__(self):
        return f"ConstantTorque({self.value})"


@ti.data_oriented
class AngularDrag:
    """Rotational drag: tau = -c omega (N m), c in N m s; spin decays at rate c / I."""

    def __init__(self, c):
        self.c = validate.scalar("c", c, low=0.0)

    def values(self) -> tuple:
        return (self.c,)

    @ti.func
    def torque(self, p, i, q, w, x, v, t):
        return -p.s(0) * w

    def __repr__(self):
        return f"AngularDrag({self.c})"


@ti.data_oriented
class SpinDampingBelow:
    """Spin damping near the ground: tau = -c omega (N m, body frame) while the particle's height
    x_y (m) is below `height`, else 0. c: N m s, >= 0; a body that has landed stops turning at
    rate c / I (1/s). Lets flakes that lie on the floor come to rest."""

    def __init__(self, c, height):
        self.c = validate.scalar("c", c, low=0.0)
        self.height = validate.scalar("height", height)

    def values(self) -> tuple:
        return (self.c, self.height)

    @ti.func
    def torque(self, p, i, q, w, x, v, t):
        tau = ti.Vector([0.0, 0.0, 0.0])
        if x[1] < p.s(1):
            tau = -p.s(0) * w
        return tau

    def __repr__(self):
        return f"SpinDampingBelow(c={self.c}, height={self.height})"


@ti.data_oriented
class Rotation:
    """Stepping for tumbling particles (see the module docstring).

    inertia: (3,) m^2, principal moments per unit mass (e.g. thin_plate(0.01, 0.02));
    torques: torque terms (ConstantTorque, AngularDrag, SpinDampingBelow, or any class with the torque hook).
    """

    def __init__(self, inertia, torques=()):
        inertia = validate.vector3("inertia", inertia)
        if min(inertia) <= 0.0:
            raise ParameterError(f"inertia={inertia} is not allowed; use three positive moments per unit mass (m^2)")
        self.inertia = inertia
        if not isinstance(torques, (list, tuple)):
            raise ParameterError(f"torques={torques!r} is not allowed; pass a list of torques")
        for k, term in enumerate(torques):
            if not hasattr(type(term), "torque"):
                raise ParameterError(
                    f"torques[{k}]={term!r} is not a torque; "
                    f"use fx.ConstantTorque, fx.AngularDrag, fx.SpinDampingBelow, ..."
                )
        self.torques = tuple(torques)

    def __repr__(self):
        return f"Rotation(inertia={self.inertia}, torques={list(self.torques)!r})"

    def check(self, sim) -> None:
        missing = [c for c in ("orientation", "angvel") if c not in sim.particles.columns]
        if missing:
            raise ParameterError(
                f"rotation needs the pool's columns orientation and angvel; missing: {', '.join(missing)} "
                f"(create fx.Particles(..., columns=['orientation', 'angvel']))"
            )

    def values(self) -> tuple:
        """The inertia (3), then each torque's values."""
        out = list(self.inertia)
        for term in self.torques:
            out.extend(term.values())
        return out

    def structure(self) -> tuple:
        return (type(self), tuple((type(term), len(term.values())) for term in self.torques))

    def bound(self, arena, offset: int) -> "Rotation":
        """A copy of this rotation whose kernels read its values from `offset` of the arena's table."""
        bound = copy.copy(self)
        bound.inertia_view = ValueView(arena, offset)
        bound.torque_views, start = [], offset + 3
        for term in self.torques:
            bound.torque_views.append(ValueView(arena, start))
            start += len(term.values())
        return bound

    def step(self, prog, pool, h: float, t: float, check: bool) -> None:
        self._rotate(prog, pool.base, pool.capacity, pool.number, h, t, check, pool.serial)

    @ti.kernel
    def _rotate(
        self,
        prog: ti.template(),
        base: ti.i32,
        n: ti.i32,
        number: ti.i32,
        h: float,
        t: float,
        check: ti.i32,
        serial: ti.template(),
    ):
        ti.loop_config(serialize=serial)  # small pools: a thread pool costs more than it saves
        for i in range(base, base + n):
            self.rotate(prog, i, number, h, t, check)

    @ti.func
    def rotate(self, prog, i, number, h, t, check):
        """One substep of slot i's rotation if it holds a live particle (the program's fused frame calls it too)."""
        p = prog.arena
        if p.alive[i]:
            inertia = self.inertia_view.v3(0)
            q, w = p.orientation[i], p.angvel[i]
            x, v = p.pos[i], p.vel[i]
            mass = p.mass[i]
            tau = ti.Vector([0.0, 0.0, 0.0])
            for k in ti.static(range(len(self.torques))):
                tau += self.torques[k].torque(self.torque_views[k], i, q, w, x, v, t)
            torque_rate = tau / (mass * inertia)  # tau / I, held over the substep
            k1 = torque_rate - vec3.cross(w, inertia * w) / inertia
            w2 = w + 0.5 * h * k1
            k2 = torque_rate - vec3.cross(w2, inertia * w2) / inertia
            w3 = w + 0.5 * h * k2
            k3 = torque_rate - vec3.cross(w3, inertia * w3) / inertia
            w4 = w + h * k3
            k4 = torque_rate - vec3.cross(w4, inertia * w4) / inertia
            w_new = w + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            q_new = quat.multiply(q, quat.exp(h * 0.5 * (w + w_new)))
            q_new /= q_new.norm()
            bad = False
            if check:
                bad = not prog.is_finite(q_new.sum() + w_new.sum())  # NaN and Inf propagate into sums
            if bad:
                prog.flag_non_finite(i, number, 4)
            else:
                p.orientation[i], p.angvel[i] = q_new, w_new
