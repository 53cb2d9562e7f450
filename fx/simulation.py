"""Simulation: the step recipe that advances a particle pool under a scene's forces.

Stepping only: it owns no particle data (that is fx.Particles) and no force parameters (those
are the force objects). Each step of dt seconds is S substeps of h = dt / S, and each substep is

    integrator stages: gather N-ary forces (springs) -> fused per-particle kernel of the local
    forces and the update -> commit: NaN/Inf sentinel, store, age, retire
    -> rotation (particles that tumble)

then, once per step (frame), the sentinel is read. S is chosen from the stability bound
(substeps="auto") or fixed by the user, who then gets StabilityError beyond the bound.

Positions and velocities are updated in place: safe because N-ary forces are gathered into their
own buffer before each stage kernel runs, multi-stage methods keep their stages in their own
buffers, and local forces read only their own particle.
"""

import math
import warnings

import numpy as np

from fx import snapshot as snapshots
from fx import stability, validate
from fx.errors import NumericalError, ParameterError, StabilityError
from fx.forces.base import Force, Rates
from fx.integrators import Integrator, SymplecticEuler
from fx.program import is_finite, program_for, values_of
from fx.state import Particles, frame_serial

_FIELD_BITS = {1: "pos", 2: "vel", 4: "orientation/angvel"}
__all__ = ["Simulation", "is_finite"]


def _with_total(each: tuple) -> tuple:
    """(the combined Rates, each) for a tuple of Rates, summed in order."""
    total = Rates()
    for rates in each:
        total = total + rates
    return total, each


class Simulation:
    """Advance `particles` under `forces` with `integrator`, dt seconds per step() (stepping).

    substeps: "auto" (the fewest per dt that are stable with a 10 % margin, but at least
    min_substeps, a floor for accuracy) or a fixed count; a fixed count beyond the stability
    bound raises StabilityError unless allow_unstable=True (then it warns). rotation: an
    fx.Rotation for pools with orientation and angvel columns. The kernels are those of its
    structure's StepProgram (fx.program): compiled once for every simulation of that structure.
    """

    def __init__(
        self,
        particles: Particles,
        forces=(),
        integrator: Integrator | None = None,
        dt: float = 1.0 / 30.0,
        substeps="auto",
        allow_unstable: bool = False,
        rotation=None,
        min_substeps: int = 1,
    ):
        if not isinstance(particles, Particles):
            raise ParameterError(f"particles={particles!r} is not allowed; pass an fx.Particles pool")
        if isinstance(forces, Force) or not isinstance(forces, (list, tuple)):
            raise ParameterError(f"forces={forces!r} is not allowed; pass a list of forces, e.g. [fx.Gravity()]")
        forces = list(forces)
        for k, force in enumerate(forces):
            if not isinstance(force, Force):
                raise ParameterError(f"forces[{k}]={force!r} is not a force; use fx.Gravity, fx.Drag, fx.Springs, ...")
        integrator = SymplecticEuler() if integrator is None else integrator
        if not isinstance(integrator, Integrator):
            raise ParameterError(
                f"integrator={integrator!r} is not allowed; use fx.Euler(), fx.SymplecticEuler(), fx.RK4(), ..."
            )
        self.dt = validate.scalar("dt", dt, low=0.0, low_open=True)
        self.auto_substeps = substeps == "auto"
        self.substeps = 1 if self.auto_substeps else validate.integer("substeps", substeps, low=1)
        self.min_substeps = validate.integer("min_substeps", min_substeps, low=1)
        self.allow_unstable = bool(allow_unstable)
        self.particles = particles
        self.integrator = integrator
        self.steps_done = 0

        advection = [f for f in forces if f.advects]
        if len(advection) > 1:
            raise ParameterError(f"forces has {len(advection)} Advect entries; allowed: at most one per scene")
        self.advection = advection[0] if advection else None
        self.force_list = tuple(f for f in forces if not f.advects)
        local = [f for f in self.force_list if f.local]
        self.accel_terms = tuple(f for f in local if f.returns_acceleration)
        self.force_terms = tuple(f for f in local if not f.returns_acceleration)
        self.pair_forces = tuple(f for f in self.force_list if not f.local)
        self.explicit_pairs = tuple(f for f in self.pair_forces if not isinstance(f, integrator.implicit_forces))
        for force in self.pair_forces:
            force.bind(particles)
        self._sentinel_out = np.zeros(2, dtype=np.int64)  # see _check_finite
        self.rotation = rotation
        if rotation is not None:
            rotation.check(self)
        integrator.check(self)
        self._program = program_for(self)
        # fused frames (StepProgram.frame): the springs' table ranges, one row per Springs (at least one row)
        self._fused = self._can_fuse()
        self._frame_serial = frame_serial(particles.capacity, self.min_substeps)
        self._spring_tables = np.array([f.table() for f in self.pair_forces] or [(0, 0, 0)], dtype=np.int32)
        self._stability_version = None
        self._report = None
        self._rates_seen = None
        self._warned = None
        self._state_dependent = any(f.rates_depend_on_state for f in self._explicit_forces())
        self._check_stability()

    @property
    def time(self) -> float:
        """Simulated time in s (steps done x dt, so it does not drift by repeated addition)."""
        return self.steps_done * self.dt

    # ------------------------------------------------------------------ the step recipe
    def step(self) -> None:
        """Advance by dt: `substeps` substeps of dt / substeps; then check the state is finite."""
        self._recheck_stability()
        program, pool = self._program, self.particles
        h = self.dt / self.substeps
        if self._fused:
            times = np.array([self.time + k * h for k in range(self.substeps)], dtype=pool.numpy_real)
            values = pool.arena.staged(values_of(self))
            program.frame(
                pool.base,
                pool.capacity,
                pool.number,
                h,
                times,
                self._spring_tables,
                values,
                pool.harvest_buffer,
                self._frame_serial,
            )
            self.steps_done += 1
            self._check_finite(pool.take_harvest())
            return
        pool.arena.load_values(values_of(self))
        if program.integrator.steps_frames:  # a frame's substeps in one launch (fx.strands), its harvest too
            flagged = program.integrator.frame(program, self, h, self.time, self.substeps)
            self.steps_done += 1
            self._check_finite(flagged)
            return
        for k in range(self.substeps):
            t = self.time + k * h
            last = k == self.substeps - 1  # the sentinel tests the frame's last substep (NaN persists)
            program.integrator.step(program, self, h, t, last)
            if program.rotation is not None:
                program.rotation.step(program, pool, h, t, last)
        self.steps_done += 1
        self._check_finite()

    def run(self, steps: int) -> None:
        """Advance by `steps` x dt."""
        for _ in range(validate.integer("steps", steps, low=0)):
            self.step()

    # ------------------------------------------------------------------ stability
    def _explicit_forces(self) -> list:
        """The forces the integrator treats explicitly: they bound its step."""
        if self.advection is not None:
            return [self.advection]  # tracers ignore every other force
        return [f for f in self.force_list if not isinstance(f, self.integrator.implicit_forces)]

    def _rates_key(self) -> tuple:
        """(combined Rates, (Rates per force)) of the forces the integrator treats explicitly."""
        return _with_total(tuple(f.rates(self.particles) for f in self._explicit_forces()))

    def _recheck_stability(self) -> None:
        """Check the stability again when particles were added, retired, loaded or got new masses
        (the particles' version moved), and each step for forces whose rates follow the velocities."""
        if self._stability_version != self.particles.version:
            self._check_stability()
        elif self._state_dependent:
            self._check_state_dependent_rates()

    def _check_stability(self) -> None:
        key = self._rates_key()
        if key == self._rates_seen and self._report is not None:
            # new particles, same rates (emitters add particles every frame): nothing to redo
            self._stability_version = self.particles.version
            return
        self._adopt_rates(key)

    def _check_state_dependent_rates(self) -> None:
        """Recompute the rates of the forces that follow the state; the others' are those last
        seen (the particles' version has not moved). New rates are adopted as at a full check."""
        if self._rates_seen is None:
            self._check_stability()
            return
        seen = self._rates_seen[1]
        each = tuple(
            force.rates(self.particles) if force.rates_depend_on_state else rates
            for force, rates in zip(self._explicit_forces(), seen)
        )
        key = _with_total(each)
        if key != self._rates_seen:
            self._adopt_rates(key)

    # ------------------------------------------------------------------ stepping state (snapshots)
    def stepping_state(self) -> snapshots.SimulationState:
        """What a snapshot records of the stepping: the steps done, the substeps in use, the rates
        they were chosen for ((total, per force) Rates) and whether a stability re-check is due."""
        return snapshots.SimulationState(
            steps_done=self.steps_done,
            substeps=self.substeps,
            rates=self._rates_seen,
            pending=self._stability_version != self.particles.version,
        )

    def load_stepping_state(self, state: snapshots.SimulationState) -> None:
        """Take back a stepping_state() (after the pool is loaded), so a resumed run re-checks
        stability (and picks substeps) exactly when the uninterrupted one would. A fixed substep
        count is this simulation's configuration, not state: it stays (benchmarks restore one
        start state and run it at many counts)."""
        self.steps_done = validate.integer("steps_done", state.steps_done, low=0)
        substeps = state.substeps if self.auto_substeps else self.substeps
        if state.rates is not None:
            with warnings.catch_warnings():
                # the original run warned once for these rates; a fixed count is checked here against
                # them (StabilityError if unstable; with allow_unstable its warning is not repeated)
                warnings.simplefilter("ignore", RuntimeWarning)
                self._adopt_rates(state.rates)
        self.substeps = substeps
        self._stability_version = None if state.pending else self.particles.version

    def _adopt_rates(self, key) -> None:
        """Stability bound, substeps (if auto) and report for the rates `key` = (total, per force)."""
        total, rates_each = key
        each = list(zip(self._explicit_forces(), rates_each))
        self._rates_seen = key
        first_order = self.advection is not None
        bound = self.integrator.stable_step(total.omega, total.gamma, first_order)
        limiting, smallest = None, math.inf
        for force, rates in each:
            own = self.integrator.stable_step(rates.omega, rates.gamma, first_order)
            if own < smallest:
                limiting, smallest = force, own
        monotone = self.integrator.monotone_step(total.gamma)
        if self.auto_substeps:
            if bound == 0.0:
                raise StabilityError(
                    f"{self.integrator.name} has no stable step for this scene (omega {total.omega:.4g} rad/s, "
                    f"gamma {total.gamma:.4g} 1/s, set by {limiting!r}); use symplectic_euler, rk4 or xpbd, "
                    f"or fix substeps with allow_unstable=True"
                )
            self.substeps = max(self.min_substeps, stability.auto_substeps(self.dt, bound, monotone))
        self._report = stability.StabilityReport(
            integrator=self.integrator.name,
            omega=total.omega,
            gamma=total.gamma,
            bound=bound,
            monotone=monotone,
            limiting_force=None if limiting is None or math.isinf(smallest) else repr(limiting),
            dt=self.dt,
            substeps=self.substeps,
            auto=self.auto_substeps,
        )
        self._stability_version = self.particles.version
        if not self._report.stable:
            message = (
                f"substep {self._report.step:.4g} s (dt={self.dt:.4g} s / substeps={self.substeps}) exceeds the "
                f"{self.integrator.name} stability bound {bound:.4g} s set by {self._report.limiting_force}; "
                f"use substeps >= {stability.auto_substeps(self.dt, bound) if bound > 0 else 'any (none is stable)'}, "
                f"substeps='auto', or another integrator"
            )
            if not self.allow_unstable:
                raise StabilityError(message)
            if message != self._warned:  # once per distinct bound, not on every re-check
                self._warned = message
                warnings.warn(message, RuntimeWarning, stacklevel=3)

    def configure(self, substeps=None, allow_unstable=None, fused=None, serial=None) -> None:
        """Change how the simulation steps after construction: substeps ("auto" or a count) and
        allow_unstable. Stability is checked again at once, as at construction (StabilityError for
        a fixed count beyond the bound unless allow_unstable). fused: False launches a kernel per
        substep where a frame would be one launch (see fused_frames); serial: a fused frame on one
        thread (True) or on the thread pool (False). Both change the speed only, never a bit; fused=True
        where the structure cannot fuse (a pool of SERIAL_BELOW slots or more, another integrator,
        N-ary forces other than springs) leaves a kernel per substep."""
        if fused is not None:
            self._fused = validate.flag("fused", fused) and self._can_fuse()
        if serial is not None:
            self._frame_serial = validate.flag("serial", serial)
        if allow_unstable is not None:
            self.allow_unstable = validate.flag("allow_unstable", allow_unstable)
        if substeps is not None:
            self.auto_substeps = substeps == "auto"
            self.substeps = 1 if self.auto_substeps else validate.integer("substeps", substeps, low=1)
        self._adopt_rates(self._rates_key())

    def _can_fuse(self) -> bool:
        return self._program.fuses and self.particles.serial

    @property
    def fused_frames(self) -> bool:
        """Whether a frame's substeps run in one launch (StepProgram.frame): for a small pool (below
        fx.state.SERIAL_BELOW slots) whose N-ary forces are springs, under a one-stage integrator."""
        return self._fused

    @property
    def frame_serial(self) -> bool:
        """Whether a fused frame runs on one thread (fx.state.frame_serial), else on the thread pool."""
        return self._frame_serial

    def stability(self) -> stability.StabilityReport:
        """The stability bound, the substeps in use and the force that set the bound (checked
        again first, as the next step would)."""
        self._recheck_stability()
        return self._report

    @property
    def flagged_count(self) -> int:
        """The non-finite events the kernels flagged since the sentinel last read them (0 after a
        step that reported them): the pool's flag_count. A loaded pool sets it to 1, so the next step
        looks at every flag."""
        return self.particles.flag_count

    def _check_finite(self, flagged: int | None = None) -> None:
        """Once a step: the pool's harvest (its deaths, and the sentinel's counter: flagged, when the
        step's kernel harvested already); a pass over the flags only when it is not zero. A particle
        that went non-finite kept its values from before the frame's last substep and has flags in
        the high bits of its alive byte (2 pos, 4 vel, 8 rotation); the pass counts them, finds the
        smallest flagged id (integer atomics: the same on every thread count) and clears them."""
        pool = self.particles
        if (pool.harvest() if flagged is None else flagged) == 0:  # the deaths into the pool's books, and the counter
            return
        self._program.take_sentinel(pool.base, pool.capacity, pool.number, pool.serial, self._sentinel_out)
        count, key = (int(v) for v in self._sentinel_out)
        if count == 0:
            return
        fields = " and ".join(name for bit, name in _FIELD_BITS.items() if key % 8 & bit)
        raise NumericalError(
            f"frame {self.steps_done}: particle id {key // 8} of pool {self.particles.name!r} got a non-finite "
            f"{fields} "
            f"({count} particles in all) with {self.integrator.name}, dt={self.dt:.4g} s, "
            f"substeps={self.substeps}; those particles keep their values from before the frame's last substep. "
            f"Try more substeps (or substeps='auto'), a smaller dt, or another integrator",
            particle=key // 8,
            count=count,
            pool=self.particles.name,
            frame=self.steps_done,
        )

    # ------------------------------------------------------------------ inspection
    def state(self) -> dict:
        """The live particles as numpy arrays ordered by id (see Particles.state)."""
        return self.particles.state()

    def net_forces(self) -> np.ndarray:
        """(n, 3) N: the net force on each live particle now (ordered by id), m a + sum of forces.

        Pinned particles report the force that acts on them (m g included) even though it does
        not move them. Springs count here even when the integrator treats them as constraints.
        """
        p, program = self.particles, self._program
        p.arena.load_values(values_of(self))
        program.accumulate_pair_forces(self, p.arena.pos, p.arena.vel, everything=True)
        out = np.empty((p.capacity, 3), p.numpy_real)  # a host array: nothing kept between calls
        program.net_force(p.base, self.time, p.serial, out)
        return out[p.live_slots()]

    def snapshot(self, **meta) -> snapshots.Snapshot:
        """The complete state now (every slot, ids, step count, stability state), to restore() bit
        for bit or fx.save(); `meta` adds to what the snapshot records about its making."""
        return snapshots.take([self], {self.particles.name: self.particles}, meta=meta)

    def restore(self, snap: snapshots.Snapshot) -> None:
        """Put the state back to a snapshot of this pool; continuing is bit-identical (a fixed
        substep count stays this simulation's own, so with the same count). A snapshot of another
        pool (capacity, columns) raises ParameterError saying what differs."""
        snapshots.restore(snap, [self], {self.particles.name: self.particles})

    def __repr__(self) -> str:
        return (
            f"Simulation(particles={self.particles.count}/{self.particles.capacity}, "
            f"forces={list(self.force_list)!r}, integrator={self.integrator!r}, "
            f"dt={self.dt!r}, substeps={self.substeps})"
        )
