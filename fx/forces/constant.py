"""Constant forces: the same on every particle at every time (kind 1 of docs/design.md's Forces)."""

import taichi as ti

from fx import validate
from fx.errors import ParameterError
from fx.forces.base import Force, Rates


@ti.data_oriented
class ConstantAcceleration(Force):
    """A constant acceleration: a = A  [m/s^2] whatever the mass. Rates: none (0, 0).
    Values: A (3)."""

    affine_exact = True

    def __init__(self, accel):
        self.value = validate.vector3("accel", accel)

    def values(self) -> tuple:
        return self.value

    @ti.func
    def accel(self, p, i, x, v, t):
        return p.v3(0)

    @ti.func
    def affine(self, p, i, t):
        return p.v3(0), 0.0

    def rates(self, particles) -> Rates:
        return Rates()  # no stiffness, no damping


@ti.data_oriented
class Gravity(ConstantAcceleration):
    """Uniform gravity: a = g  [m/s^2], the same for every mass.

    g: (3,) m/s^2, default (0, -9.81, 0) (y is up).
    """

    def __init__(self, g=(0.0, -9.81, 0.0)):
        self.value = validate.vector3("g", g)

    @property
    def g(self):
        return self.value

    def __repr__(self) -> str:
        return f"Gravity(g={self.value})"


@ti.data_oriented
class ConstantForce(Force):
    """A constant force: f = F  [N], so a = F / m (heavier particles accelerate less). Rates: none (0, 0).
    Values: F (3)."""

    affine_exact = True

    def __init__(self, force):
        self.value = validate.vector3("force", force)

    def values(self) -> tuple:
        return self.value

    @ti.func
    def force(self, p, i, x, v, t):
        return p.v3(0)

    @ti.func
    def affine(self, p, i, t):
        return p.v3(0), 0.0

    def rates(self, particles) -> Rates:
        return Rates()  # no stiffness, no damping


def Constant(force=None, accel=None):
    """A constant force (N, divided by mass) or a constant acceleration (m/s^2): give exactly one."""
    if (force is None) == (accel is None):
        raise ParameterError("Constant needs exactly one of force=(fx, fy, fz) [N] or accel=(ax, ay, az) [m/s^2]")
    return ConstantForce(force) if force is not None else ConstantAcceleration(accel)
