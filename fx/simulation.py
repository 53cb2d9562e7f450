"""Simulation: the step recipe that advances a particle pool under a scene's forces.

Stepping only: it owns no particle data (that is fx.Particles) and no force parameters (those
are the force objects). Each step of dt seconds is `substeps` substeps of h = dt / substeps:

    accumulate N-ary forces (springs) from the state at the start of the substep
    -> one fused kernel per particle: local accelerations + N-ary force / m, integrate, age, retire

Positions and velocities are updated in place: safe because every N-ary force was gathered into
its own buffer before the fused kernel runs, and local forces read only their own particle.
"""


import numpy as np
import taichi as ti

from fx import validate
from fx.errors import ParameterError
from fx.forces.base import Force
from fx.integrators import Integrator, SymplecticEuler
from fx.state import Particles


@ti.data_oriented
class Simulation:
    """Advance `particles` under `forces` with `integrator`, dt seconds per step() (stepping)."""

    def __init__(self, particles: Particles, forces=(), integrator: Integrator | None = None,
                 dt: float = 1.0 / 30.0, substeps: int = 1):
        if not isinstance(particles, Particles):
            raise ParameterError(f"particles={particles!r} is not allowed; pass an fx.Particles pool")
        forces = list(forces)
        for k, force in enumerate(forces):
            if not isinstance(force, Force):
                raise ParameterError(f"forces[{k}]={force!r} is not a force; use fx.Gravity, fx.Drag, fx.Springs, ...")
        integrator = SymplecticEuler() if integrator is None else integrator
        if not isinstance(integrator, Integrator):
            raise ParameterError(f"integrator={integrator!r} is not allowed; use fx.Euler(), fx.SymplecticEuler(), ...")
        self.dt = validate.scalar("dt", dt, low=0.0, low_open=True)
        self.substeps = validate.integer("substeps", substeps, low=1)
        self.particles = particles
        self.force_list = tuple(forces)
        self.integrator = integrator
        self.steps_done = 0

        self._accel_terms = tuple(f for f in forces if f.local and f.returns_acceleration)
        self._force_terms = tuple(f for f in forces if f.local and not f.returns_acceleration)
        self._pair_forces = tuple(f for f in forces if not f.local)
        for force in self._pair_forces:
            force.bind(particles)
        self._has_pairs = bool(self._pair_forces)
        # the N-ary force buffer (N per slot); a 1-slot dummy keeps kernels compilable without springs
        self.pair_force = ti.Vector.field(3, particles.real, particles.capacity if self._has_pairs else 1)
        self._net_force = None
        integrator.bind(self)

    @property
    def time(self) -> float:
        """Simulated time in s (steps done x dt, so it does not drift by repeated addition)."""
        return self.steps_done * self.dt

    # ------------------------------------------------------------------ the step recipe
    def step(self) -> None:
        """Advance by dt: `substeps` substeps of dt / substeps."""
        h = self.dt / self.substeps
        for k in range(self.substeps):
            t = self.time + k * h
            self.integrator.step(self, h, t)
        self.steps_done += 1

    def run(self, steps: int) -> None:
        """Advance by `steps` x dt."""
        for _ in range(validate.integer("steps", steps, low=0)):
            self.step()

    # ------------------------------------------------------------------ force evaluation
    def accumulate_pair_forces(self, x, v) -> None:
        """Fill pair_force (N per slot) with the N-ary forces at positions x, velocities v."""
        if self._has_pairs:
            self.pair_force.fill(0.0)
            for force in self._pair_forces:
                force.accumulate(x, v, self.pair_force)

    @ti.func
    def local_terms(self, i, x, v, t):
        """(sum of local accelerations in m/s^2, sum of local forces in N) on slot i at (x, v, t)."""
        accel = ti.Vector([0.0, 0.0, 0.0])
        force = ti.Vector([0.0, 0.0, 0.0])
        for k in ti.static(range(len(self._accel_terms))):
            accel += self._accel_terms[k].accel(i, x, v, t)
        for k in ti.static(range(len(self._force_terms))):
            force += self._force_terms[k].force(i, x, v, t)
        if ti.static(self._has_pairs):
            force += self.pair_force[i]
        return accel, force

    @ti.func
    def acceleration(self, i, x, v, t):
        """Net acceleration (m/s^2) of slot i at (x, v, t); zero for pinned particles."""
        accel, force = self.local_terms(i, x, v, t)
        inv_m = self.particles.inv_mass[i]
        a = ti.Vector([0.0, 0.0, 0.0])
        if inv_m > 0.0:
            a = accel + inv_m * force
        return a

    # ------------------------------------------------------------------ one-stage methods
    def advance_one_stage(self, integrator, h: float, t: float) -> None:
        """One substep of a one-stage integrator (it provides @ti.func update(x, v, a, h))."""
        p = self.particles
        self.accumulate_pair_forces(p.pos, p.vel)
        self._advance(integrator, h, t)

    @ti.kernel
    def _advance(self, integrator: ti.template(), h: float, t: float):
        p = self.particles
        for i in range(p.capacity):
            if p.alive[i]:
                x, v = p.pos[i], p.vel[i]
                p.pos[i], p.vel[i] = integrator.update(x, v, self.acceleration(i, x, v, t), h)
                p.age[i] += h
                if p.age[i] >= p.life[i]:
                    p.alive[i] = ti.u8(0)

    # ------------------------------------------------------------------ inspection
    def state(self) -> dict:
        """The live particles as numpy arrays ordered by id (see Particles.state)."""
        return self.particles.state()

    def forces(self) -> np.ndarray:
        """(n, 3) N: the net force on each live particle now (ordered by id), m a + sum of forces.

        Pinned particles report the force that acts on them (m g included) even though it does
        not move them.
        """
        p = self.particles
        if self._net_force is None:
            self._net_force = ti.Vector.field(3, p.real, p.capacity)
        self.accumulate_pair_forces(p.pos, p.vel)
        self._evaluate_net_force(self.time)
        return self._net_force.to_numpy()[p.live_slots()]

    @ti.kernel
    def _evaluate_net_force(self, t: float):
        p = self.particles
        for i in range(p.capacity):
            accel, force = self.local_terms(i, p.pos[i], p.vel[i], t)
            self._net_force[i] = p.mass[i] * accel + force

    def __repr__(self) -> str:
        return (f"Simulation(particles={self.particles.count}/{self.particles.capacity}, "
                f"forces={list(self.force_list)!r}, integrator={self.integrator!r}, "
                f"dt={self.dt!r}, substeps={self.substeps})")
