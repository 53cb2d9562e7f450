"""What every force shares: the hook it implements and the rates it reports for the stability bound.

A force is a parameter object, never particle data. Its numbers reach the kernels as run-time
data: values() gives them, in the order its hooks read them, and the hooks read them through a
view p of the simulation's value table (p.s(k) a number, p.v3(k) three, from the k-th value on),
so a force with other values runs the same compiled kernel. What the kernel itself depends on
(the class and any static setting) is structure(): forces of one structure share kernels.
Local forces depend only on the particle's own state and implement one hook,

    @ti.func accel(self, p, i, x, v, t) -> vec3   # m/s^2, independent of mass (gravity, wind, flow)
    @ti.func force(self, p, i, x, v, t) -> vec3   # N, divided by the particle's mass (drag, walls)

with i the particle's slot in its arena (p.arena: the fields), x (m) and v (m/s) the state to
evaluate at (an integrator's stage state, not necessarily the stored one) and t (s) the time.
Forces that are affine in v with constant coefficients also give @ti.func affine(self, p, i, t)
-> (A, k) with accel = A - k v (or force = F - c v) and set affine_exact, which the Exponential
integrator needs.

Every force reports rates(particles) -> Rates for the stability bound. Both are checked when a
subclass is defined: a concrete force without rates(), or with both accel and force, is a
TypeError; an intermediate base sets abstract = True in its own class body to be left out. A force
whose rates follow the particles' velocities (not only the live set and the masses) sets
rates_depend_on_state, and the simulation re-checks its rates every step.

The simulation fuses every local force of a scene into one kernel with a ti.static loop, so a
scene compiles exactly the terms it uses, once per structure.

N-ary forces (springs) couple particles; they subclass PairForce and fill a per-slot force
buffer by gathering over a neighbour table (no float atomics, so results do not depend on
thread count).
"""

from __future__ import annotations

import dataclasses
import inspect
import math


@dataclasses.dataclass(frozen=True)
class Rates:
    """The fastest rates a force adds to the linearised dynamics, for the stability bound.

    omega: rad/s, an upper bound on the largest natural frequency (sqrt of stiffness / mass);
    gamma: 1/s, an upper bound on the largest damping rate (damping coefficient / mass).
    For a sum of forces the stiffnesses add (omega^2) and so do the damping rates (Gershgorin).
    """

    omega: float = 0.0
    gamma: float = 0.0

    def __add__(self, other: Rates) -> Rates:
        return Rates(math.hypot(self.omega, other.omega), self.gamma + other.gamma)


def max_inv_mass(particles) -> float:
    """Largest 1/m (1/kg) over live particles; 0 when all are pinned or none is live."""
    return particles.rate_maxima()[0]


def max_speed(particles) -> float:
    """Largest |v| (m/s) over live particles; 0 when none is live."""
    return particles.rate_maxima()[1]


def _parameters(hook) -> list:
    """The parameter names of a hook (a @ti.func keeps the function it wraps)."""
    function = getattr(hook, "__wrapped__", None) or getattr(hook, "func", None) or hook
    return list(inspect.signature(function).parameters)


class Force:
    """Base of all forces (parameters only; see the module docstring for the hooks)."""

    abstract = True  # read from each class's own body: subclasses are concrete unless they say so
    local = True
    advects = False  # True for Advect: it replaces x' = v by x' = u(x, t)
    affine_exact = False  # True when affine(i, t) describes the force exactly
    rates_depend_on_state = False  # True when rates() follows the velocities, not just masses and live set

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        if cls.__dict__.get("abstract", False):
            return
        if cls.rates is Force.rates:
            raise TypeError(
                f"{cls.__name__} does not implement rates(self, particles) -> Rates; add it "
                f"(return fx.Rates() when the force adds no stiffness or damping)"
            )
        if hasattr(cls, "accel") and hasattr(cls, "force"):
            raise TypeError(
                f"{cls.__name__} defines both accel() and force(); keep one hook (accel in m/s^2 or force in N)"
            )
        if cls.local and not cls.advects and not (hasattr(cls, "accel") or hasattr(cls, "force")):
            raise TypeError(
                f"{cls.__name__} has no hook; add accel(self, p, i, x, v, t) -> m/s^2 or "
                f"force(self, p, i, x, v, t) -> N"
            )
        for hook in ("accel", "force"):
            names = _parameters(cls.__dict__[hook]) if hook in cls.__dict__ else ["self", "p"]
            if names[:2] != ["self", "p"]:
                raise TypeError(
                    f"{cls.__name__}.{hook} takes {names}; write {hook}(self, p, i, x, v, t), "
                    f"reading its numbers through p (p.s(k), p.v3(k): values() in order)"
                )

    @property
    def returns_acceleration(self) -> bool:
        return hasattr(type(self), "accel")

    def values(self) -> tuple:
        """The force's numbers, in the order its hooks read them (none by default)."""
        return ()

    def structure(self) -> tuple:
        """What its compiled hooks depend on beyond values(): the class, and static settings."""
        return (type(self), len(self.values()))

    def rates(self, particles) -> Rates:
        """The rates this force adds for these particles (see Rates); every concrete force implements it."""
        raise NotImplementedError(f"{type(self).__name__}.rates")

    def __repr__(self) -> str:
        shown = (bool, int, float, str, tuple)
        fields = ", ".join(
            f"{k}={v!r}" for k, v in vars(self).items() if not k.startswith("_") and isinstance(v, shown)
        )
        return f"{type(self).__name__}({fields})"


class PairForce(Force):
    """Base of N-ary forces: bound to a pool, they add into a per-slot force buffer (N)."""

    abstract = True
    local = False

    def bind(self, particles) -> None:
        """Resolve particle ids to slots and allocate the force's own tables."""
        raise NotImplementedError

    def accumulate(self, x, v, out, overwrite: bool = False) -> None:
        """Add this force (N) on every slot, evaluated at positions x and velocities v, into out
        (or write it there, with overwrite, which saves clearing the buffer first)."""
        raise NotImplementedError
