"""Time integrators: how a substep of h seconds turns forces into new positions and velocities.

Stepping only: an integrator holds its settings and, once bound to a step program (fx.program),
its stage buffers (the arena's scratch, made only when chosen); never particle data. Every
integrator works on any simulation, through the @ti.func hooks its program provides:

    prog.acceleration(i, x, v, t)  m/s^2, all forces on slot i evaluated at (x, v, t)
    prog.drift(i, x, v, t)         m/s, dx/dt: v, or the flow velocity for advected tracers
    prog.commit(i, number, x0, v0, x, v, t, h, check)  store the new state; with check (the last
                                   substep of a frame), keep x0, v0 and flag the particle if it is not finite

A step runs over one pool's slots (its arena's base .. base + capacity - 1).

| method          | order | force evals | stability (x'' = -w^2 x - g x')                      |
|-----------------|-------|-------------|------------------------------------------------------|
| Euler           | 1     | 1           | none undamped; h < g/w^2 damped; h g < 2 drag         |
| SymplecticEuler | 1     | 1           | h^2 w^2 + 2 h g < 4                                   |
| Midpoint (RK2)  | 2     | 2           | none undamped (|R|^2 = 1 + (hw)^4/4); h g < 2 drag    |
| RK4             | 4     | 4           | h w < 2.83 undamped; h g < 2.785 drag                 |
| Exponential     | exact | 1           | unconditional (gravity, constant, linear drag, wind)  |
| XPBD            | 1     | 1 + sweeps  | springs unconditional; other forces as symplectic     |
"""

import math

import numpy as np
import taichi as ti

from fx import validate
from fx.errors import ParameterError
from fx.forces.springs import Springs
from fx.stability import largest_monotone_step, largest_stable_step, symplectic_euler_step


class Integrator:
    """Base of integrators (stepping)."""

    name = "integrator"
    order = 1
    evaluations = 1  # force evaluations per substep
    implicit_forces = ()  # force types the method treats implicitly (left out of the stability bound)
    fuses_substeps = False  # whether a frame's substeps can run in one kernel (OneStage's can)
    # whether it runs a frame's substeps itself: frame(prog, sim, h, t, substeps), which harvests the pool's
    # deaths and returns the sentinel's count (Particles.take_harvest)
    steps_frames = False

    def settings(self) -> dict:
        """The constructor arguments that make an integrator like this one (none by default)."""
        return {}

    def fresh(self) -> "Integrator":
        """A new, unbound integrator with the same settings (a bound one belongs to its program)."""
        return type(self)(**self.settings())

    def structure(self) -> tuple:
        """What its kernels depend on: its kind and settings."""
        return (type(self), tuple(sorted(self.settings().items())))

    def check(self, sim) -> None:
        """ParameterError if the simulation's forces do not suit the method (nothing by default)."""

    def bind(self, prog) -> None:
        """Take the stage buffers the method needs from the program's arena (none by default)."""

    def step(self, prog, sim, h: float, t: float, check: bool) -> None:
        """Advance every live particle of the simulation's pool by h seconds from time t, with the
        program's kernels (check: test for NaN/Inf)."""
        raise NotImplementedError

    def amplification(self, z):
        """R(z) for y' = lambda y, z = h lambda (complex array)."""
        raise NotImplementedError

    # Methods that are stable on oscillators only thanks to damping (Euler, Midpoint) must not count
    # on it: the forces report an upper bound on gamma (Gershgorin), and a smaller true damping
    # gives a smaller stable step, so the bound would be unsafe (a damped hair chain blew up).
    needs_damping = False

    def stable_step(self, omega: float, gamma: float, first_order: bool = False) -> float:
        """Largest stable substep (s) for these rates; inf if unlimited, 0 if none."""
        if self.needs_damping and omega > 0.0:
            gamma = 0.0
        return largest_stable_step(self.amplification, omega, gamma)

    def monotone_step(self, gamma: float) -> float:
        """Largest substep (s) at which drag of rate gamma decays without overshoot."""
        return largest_monotone_step(self.amplification, gamma)

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


@ti.data_oriented
class OneStage(Integrator):
    """A one-stage method: the subclass gives @ti.func update(sim, i, x, v, t, h) -> (x', v').
    Its substeps can run a frame at a time in one kernel (fx.program.StepProgram.frame)."""

    fuses_substeps = True

    def step(self, prog, sim, h, t, check):
        pool = sim.particles
        prog.accumulate_pair_forces(sim, prog.arena.pos, prog.arena.vel)
        self._step(prog, pool.base, pool.capacity, pool.number, h, t, check, pool.serial)

    @ti.kernel
    def _step(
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
            self.advance(prog, i, number, h, t, check)

    @ti.func
    def advance(self, prog, i, number, h, t, check):
        """One substep of slot i if it holds a live particle (the program's fused frame calls it too)."""
        p = prog.arena
        if p.alive[i]:
            x, v = p.pos[i], p.vel[i]
            x_new, v_new = self.update(prog, i, x, v, t, h)
            prog.commit(i, number, x, v, x_new, v_new, t, h, check)


@ti.data_oriented
class Euler(OneStage):
    """Explicit (forward) Euler, the first-order method: p(t + h) = p(t) + h pdot(t).

    x' = x + h v, v' = v + h a, both from the old state. Order 1, one force evaluation, R = 1 + z.
    Undamped oscillators gain energy by (1 + h^2 w^2) every step at any h: no stable step.
    """

    name = "euler"
    needs_damping = True

    @ti.func
    def update(self, prog, i, x, v, t, h):
        return x + h * prog.drift(i, x, v, t), v + h * prog.acceleration(i, x, v, t)

    def amplification(self, z):
        return 1.0 + z


@ti.data_oriented
class SymplecticEuler(OneStage):
    """Symplectic (semi-implicit) Euler: v' = v + h a(x, v), then x' = x + h v'.

    Order 1, one force evaluation. Stable for h^2 w^2 + 2 h g < 4 (h w < 2 undamped, h g < 2
    drag); energy oscillates within ~h w / 2 and does not drift. Under constant g:
    v_n = v0 + n g h, x_n = x0 + n h v0 + g h^2 n (n + 1) / 2 (a y error of -g h t / 2).
    For advected tracers (x' = u(x)) it is plain Euler.
    """

    name = "symplectic_euler"

    @ti.func
    def update(self, prog, i, x, v, t, h):
        v_new = v + h * prog.acceleration(i, x, v, t)
        return x + h * prog.drift(i, x, v_new, t), v_new

    def amplification(self, z):
        return 1.0 + z  # used for advected tracers only

    def stable_step(self, omega, gamma, first_order=False):
        if first_order:
            return super().stable_step(omega, gamma)
        return symplectic_euler_step(omega, gamma)


@ti.data_oriented
class Exponential(OneStage):
    """The exact update for a = A - k v (constant acceleration plus linear drag and wind).

    With z = k h, e = exp(-z), phi1 = (1 - e) / z, phi2 = (z - 1 + e) / z^2 (Taylor series for
    z < 0.1, where the closed forms cancel):
        v' = e v + h phi1 A,     x' = x + h phi1 v + h^2 phi2 A
    Exact at any h, including h k > 2 where explicit methods diverge; unconditionally stable;
    one evaluation (each force's @ti.func affine(i, t) -> (A or F, k or c)). Gusting wind is
    sampled at mid-step, so a time-varying w(t) is integrated to second order.
    Scenes with other forces (springs, flow and force fields, quadratic drag) are refused.
    """

    name = "exponential"
    order = math.inf

    def check(self, sim):
        unsupported = [repr(f) for f in sim.force_list if not getattr(f, "affine_exact", False)]
        if unsupported or sim.advection is not None:
            names = ", ".join(unsupported + ([repr(sim.advection)] if sim.advection is not None else []))
            raise ParameterError(
                f"integrator=Exponential is exact only for Gravity, Constant, linear Drag and Wind; "
                f"this scene also has {names}; use rk4, symplectic_euler or xpbd"
            )

    @ti.func
    def update(self, prog, i, x, v, t, h):
        accel, rate = prog.affine(i, t + 0.5 * h)
        z = rate * h
        e = ti.exp(-z)
        phi1 = 0.0
        phi2 = 0.0
        if z < 0.1:
            # sum_k (-z)^k / (k + 1)!  and  sum_k (-z)^k / (k + 2)!, k = 0..6 (error < z^7 / 8!)
            term1 = 1.0
            term2 = 0.5
            for k in ti.static(range(7)):
                phi1 += term1
                phi2 += term2
                term1 *= -z / (k + 2)
                term2 *= -z / (k + 3)
        else:
            big = ti.max(z, 0.1)  # = z here; spelled so the compiler sees no division by zero
            phi1 = (1.0 - e) / big
            phi2 = (big - 1.0 + e) / (big * big)
        return x + h * phi1 * v + h * h * phi2 * accel, e * v + h * phi1 * accel

    def stable_step(self, omega, gamma, first_order=False):
        return math.inf

    def monotone_step(self, gamma):
        return math.inf


@ti.data_oriented
class ExplicitRK(Integrator):
    """An explicit Runge-Kutta method whose stages each use only the one before:
    stage s is evaluated at y0 + h a[s-1] k[s-1], and y' = y0 + h sum_s b[s] k[s].

    Two stage buffers (position and velocity at the stage) plus two accumulators when more than
    the last weight is non-zero; allocated only when the method is bound to a simulation.
    """

    def __init__(self, a, b, c):
        self.a, self.b, self.c = tuple(a), tuple(b), tuple(c)
        self.evaluations = len(self.b)
        self._accumulate = any(w != 0.0 for w in self.b[:-1])

    def settings(self) -> dict:
        return {"a": self.a, "b": self.b, "c": self.c}

    def __repr__(self) -> str:
        return f"ExplicitRK(a={self.a}, b={self.b}, c={self.c})"

    def bind(self, prog):
        arena = prog.arena
        self.stage_x, self.stage_v = arena.scratch("stage_x"), arena.scratch("stage_v")
        if self._accumulate:
            self.sum_x, self.sum_v = arena.scratch("sum_x"), arena.scratch("sum_v")

    def step(self, prog, sim, h, t, check):
        pool = sim.particles
        for s in range(self.evaluations):
            if s == 0:
                prog.accumulate_pair_forces(sim, prog.arena.pos, prog.arena.vel)
            else:
                prog.accumulate_pair_forces(sim, self.stage_x, self.stage_v)
            last = check and s == self.evaluations - 1
            self._stage(prog, s, pool.base, pool.capacity, pool.number, h, t, last, pool.serial)

    @ti.kernel
    def _stage(
        self,
        prog: ti.template(),
        s: ti.template(),
        base: ti.i32,
        n: ti.i32,
        number: ti.i32,
        h: float,
        t: float,
        check: ti.i32,
        serial: ti.template(),
    ):
        p = prog.arena
        last = ti.static(s == len(self.b) - 1)
        ti.loop_config(serialize=serial)  # small pools: a thread pool costs more than it saves
        for i in range(base, base + n):
            if p.alive[i]:
                x0, v0 = p.pos[i], p.vel[i]
                xs, vs = x0, v0
                if ti.static(s > 0):
                    xs, vs = self.stage_x[i], self.stage_v[i]
                ts = t + self.c[s] * h
                kx = prog.drift(i, xs, vs, ts)
                kv = prog.acceleration(i, xs, vs, ts)
                if ti.static(self._accumulate):
                    if ti.static(s == 0):
                        self.sum_x[i] = self.b[s] * kx
                        self.sum_v[i] = self.b[s] * kv
                    elif ti.static(not last):
                        self.sum_x[i] += self.b[s] * kx
                        self.sum_v[i] += self.b[s] * kv
                if ti.static(last):
                    dx = self.b[s] * kx
                    dv = self.b[s] * kv
                    if ti.static(self._accumulate):
                        dx += self.sum_x[i]
                        dv += self.sum_v[i]
                    prog.commit(i, number, x0, v0, x0 + h * dx, v0 + h * dv, t, h, check)
                else:
                    self.stage_x[i] = x0 + (h * self.a[s]) * kx
                    self.stage_v[i] = v0 + (h * self.a[s]) * kv

    def amplification(self, z):
        stage = np.ones_like(z)
        total = np.zeros_like(z)
        for s, weight in enumerate(self.b):
            k = z * stage
            total = total + weight * k
            if s < len(self.a):
                stage = 1.0 + self.a[s] * k
        return 1.0 + total


@ti.data_oriented
class Midpoint(ExplicitRK):
    """The explicit midpoint method (RK2): k1 = f(y), k2 = f(y + h/2 k1), y' = y + h k2.

    Order 2, two force evaluations. R = 1 + z + z^2/2: on an undamped oscillator |R|^2 =
    1 + (h w)^4 / 4 > 1, so energy grows slowly at any h; with damping g it is stable for
    (h w)^3 / 4 < g / w roughly; h g < 2 for pure drag. Good for flow fields (a vortex tracer
    keeps its radius within 10 % over 50 turns at 30 fps, where Euler spirals out 600-fold).
    """

    name = "midpoint"
    order = 2
    needs_damping = True

    def __init__(self):
        super().__init__(a=(0.5,), b=(0.0, 1.0), c=(0.0, 0.5))

    def settings(self) -> dict:
        return {}  # the tableau is the method's own

    def __repr__(self):
        return "Midpoint()"


@ti.data_oriented
class RK4(ExplicitRK):
    """The classic fourth-order Runge-Kutta method.

    Order 4, four force evaluations. Stable for h w < 2 sqrt(2) = 2.83 on an undamped oscillator
    (slightly dissipative there) and h g < 2.785 for drag. At equal force evaluations it beats
    the first-order methods by orders of magnitude on smooth forces (not on contact).
    """

    name = "rk4"
    order = 4

    def __init__(self):
        super().__init__(a=(0.5, 0.5, 1.0), b=(1 / 6, 1 / 3, 1 / 3, 1 / 6), c=(0.0, 0.5, 0.5, 1.0))

    def settings(self) -> dict:
        return {}  # the tableau is the method's own

    def __repr__(self):
        return "RK4()"


@ti.data_oriented
class XPBD(Integrator):
    """Extended position-based dynamics for stiff springs (Macklin, Mueller, Chentanez 2016).

    Each substep: a symplectic-Euler predictor under every force but the springs, then
    `iterations` Gauss-Seidel sweeps projecting each spring as a compliant distance constraint,
    then v = (x - x_prev) / h. For spring s with C = |dx| - r, n = dx / |dx|,
    compliance alpha~ = 1 / (ks h^2) and damping gamma = kd / (ks h) (Macklin eq. 26):

        dlambda = (-C - alpha~ lambda - gamma n . (dx_i - dx_j)) / ((1 + gamma)(w_i + w_j) + alpha~)
        x_i += w_i dlambda n,   x_j -= w_j dlambda n,   lambda += dlambda

    (w = 1/m, dx_i = x_i - x_i_prev). The sweep visits springs color by color (a greedy graph
    coloring: no two springs of a color share a particle), so each color runs in parallel
    without atomics and the result does not depend on the thread count.
    Order 1. Springs are unconditionally stable (they are implicit); the other forces keep the
    symplectic Euler bound. With many small substeps and one iteration it converges to the
    elastic answer ("Small Steps", Macklin et al. 2019); with few substeps it is stiffer and damped.
    """

    name = "xpbd"
    implicit_forces = (Springs,)

    def __init__(self, iterations: int = 1):
        self.iterations = validate.integer("iterations", iterations, low=1)

    def settings(self) -> dict:
        return {"iterations": self.iterations}

    def __repr__(self):
        return f"XPBD(iterations={self.iterations})"

    def bind(self, prog):
        self.prev_x, self.prev_v = prog.arena.scratch("prev_x"), prog.arena.scratch("prev_v")

    def step(self, prog, sim, h, t, check):
        pool = sim.particles
        springs = [f for f in sim.pair_forces if isinstance(f, Springs)]
        self._predict(prog, pool.base, pool.capacity, h, t, pool.serial)
        for force in springs:
            force.arena.kernels.clear_multipliers(force.start, force.count)
        for _ in range(self.iterations):
            for force in springs:
                for start, end in force.colors:
                    force.arena.kernels.project(prog.arena, self.prev_x, force.start, start, end, h, pool.serial)
        self._finish(prog, pool.base, pool.capacity, pool.number, h, t, check, pool.serial)

    @ti.kernel
    def _predict(self, prog: ti.template(), base: ti.i32, n: ti.i32, h: float, t: float, serial: ti.template()):
        p = prog.arena
        ti.loop_config(serialize=serial)  # small pools: a thread pool costs more than it saves
        for i in range(base, base + n):
            if p.alive[i]:
                x, v = p.pos[i], p.vel[i]
                self.prev_x[i], self.prev_v[i] = x, v
                v_new = v + h * prog.acceleration(i, x, v, t)
                p.vel[i] = v_new
                p.pos[i] = x + h * prog.drift(i, x, v_new, t)

    @ti.kernel
    def _finish(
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
        p = prog.arena
        ti.loop_config(serialize=serial)  # small pools: a thread pool costs more than it saves
        for i in range(base, base + n):
            if p.alive[i]:
                x = p.pos[i]
                prog.commit(i, number, self.prev_x[i], self.prev_v[i], x, (x - self.prev_x[i]) / h, t, h, check)

    def amplification(self, z):
        return 1.0 + z  # the symplectic Euler predictor's, for the forces it treats explicitly

    def stable_step(self, omega, gamma, first_order=False):
        return SymplecticEuler().stable_step(omega, gamma, first_order)


INTEGRATORS = {cls.name: cls for cls in (Euler, SymplecticEuler, Midpoint, RK4, Exponential, XPBD)}
