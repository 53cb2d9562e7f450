"""Time integrators: how a step turns accelerations into new positions and velocities.

Stepping only: an integrator owns no particle data. Every integrator works on any Simulation;
the simulation supplies the fused acceleration of the scene's forces, a(i, x, v, t) in m/s^2.

The one-stage methods below differ only in which velocity moves the position:

    Euler (the notes' method):  x' = x + h v,   v' = v + h a(x, v, t)
    SymplecticEuler:            v' = v + h a(x, v, t),   x' = x + h v'

(h in s.) Both are first order and cost one force evaluation per step.
"""

from __future__ import annotations

import taichi as ti


class Integrator:
    """Base of integrators (stepping; settings only)."""

    name = "integrator"
    order = 1
    evaluations = 1  # force evaluations per step

    def bind(self, sim) -> None:
        """Allocate stage buffers for this simulation (none for one-stage methods)."""

    def step(self, sim, h: float, t: float) -> None:
        """Advance every live particle of sim by h seconds from time t."""
        sim.advance_one_stage(self, h, t)

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


@ti.data_oriented
class Euler(Integrator):
    """Explicit (forward) Euler, the method of the notes: p(t + h) = p(t) + h pdot(t).

    x' = x + h v and v' = v + h a, both from the old state. Order 1, one force evaluation.
    Stability: undamped oscillators gain energy by (1 + h^2 w^2) every step at any h (no stable
    step); a damped spring needs h < c/k; pure drag needs h gamma < 2 (and < 1 for no sign flips).
    """

    name = "euler"

    @ti.func
    def update(self, x, v, a, h):
        return x + h * v, v + h * a


@ti.data_oriented
class SymplecticEuler(Integrator):
    """Symplectic (semi-implicit) Euler: v' = v + h a, then x' = x + h v'.

    Order 1, one force evaluation. Stability: h w < 2 undamped, h^2 w^2 + 2 h gamma < 4 with
    damping, h gamma < 2 for pure drag. Energy oscillates within ~h w / 2 and does not drift.
    Under constant g: v_n = v0 + n g h, x_n = x0 + n h v0 + g h^2 n (n + 1) / 2.
    """

    name = "symplectic_euler"

    @ti.func
    def update(self, x, v, a, h):
        v_new = v + h * a
        return x + h * v_new, v_new


INTEGRATORS = {cls.name: cls for cls in (Euler, SymplecticEuler)}
