"""Step programs: the compiled substep shared by every simulation of one structure (stepping).

A simulation's structure is its arena, its integrator's kind and settings, the kinds and static
settings of its forces (Force.structure()), of its tracer flow and of its rotation; its numbers
are values. Every simulation of one structure runs one StepProgram: its kernels are compiled
once, and a simulation loads its own values into the arena's table (ValueView) before it steps.
So a rebuilt or re-tuned scene compiles nothing unless its structure is new.

The program holds the hooks integrators call: acceleration, affine, drift, commit (store, age,
retire, the NaN sentinel's flags) and the sentinel's and net force's kernels. Loops run over one
pool's global slots, base .. base + n - 1; `number` is the pool's sentinel counter.
"""

import taichi as ti

from fx import runtime
from fx.arena import ValueView
from fx.state import harvest_deaths


@ti.func
def is_finite(value):
    """False for NaN and +-Inf: the exponent bits are all ones exactly then (IEEE 754). One integer
    test instead of isnan + isinf, and immune to fast-math assuming NaNs away."""
    result = True
    if ti.static(runtime.real() == ti.f64):
        result = (ti.bit_cast(value, ti.u64) & ti.u64(0x7FF0000000000000)) != ti.u64(0x7FF0000000000000)
    else:
        result = (ti.bit_cast(value, ti.u32) & ti.u32(0x7F800000)) != ti.u32(0x7F800000)
    return result


def structure(sim) -> tuple:
    """What a simulation's compiled substep depends on (see the module docstring)."""
    terms = tuple(f.structure() for f in sim.accel_terms + sim.force_terms)
    pairs = tuple((f.structure(), isinstance(f, sim.integrator.implicit_forces)) for f in sim.pair_forces)
    flow = sim.advection.structure() if sim.advection is not None else None
    turning = sim.rotation.structure() if sim.rotation is not None else None
    return (id(sim.particles.arena), sim.integrator.structure(), terms, pairs, flow, turning)


_PROGRAMS: dict = {}  # structure -> StepProgram


def program_for(sim) -> "StepProgram":
    """The program of the simulation's structure, made (and compiled on first use) once."""
    key = structure(sim)
    if key not in _PROGRAMS:
        _PROGRAMS[key] = StepProgram(sim)
    return _PROGRAMS[key]


def values_of(sim) -> list:
    """The simulation's run-time values, in the table's order: the local forces', the flow's, the
    rotation's."""
    out = []
    for force in sim.accel_terms + sim.force_terms:
        out.extend(force.values())
    if sim.advection is not None:
        out.extend(sim.advection.values())
    if sim.rotation is not None:
        out.extend(sim.rotation.values())
    return out


@ti.data_oriented
class StepProgram:
    """The substep kernels and hooks of one simulation structure (stepping; see the module docstring).

    It keeps the first simulation's force, flow and rotation objects for their static settings
    only: every number comes from the value table."""

    def __init__(self, sim):
        self.arena = sim.particles.arena
        self.accel_terms, self.force_terms = sim.accel_terms, sim.force_terms
        # whether there are N-ary forces (explicit ones): the forces themselves are each simulation's own
        self.has_pairs, self.has_explicit_pairs = bool(sim.pair_forces), bool(sim.explicit_pairs)
        self.advection = sim.advection
        self.advected = sim.advection is not None  # a plain bool for ti.static
        offset, self.accel_views, self.force_views = 0, [], []
        for terms, views in ((self.accel_terms, self.accel_views), (self.force_terms, self.force_views)):
            for force in terms:
                views.append(ValueView(self.arena, offset))
                offset += len(force.values())
        self.flow_view = ValueView(self.arena, offset)
        offset += len(sim.advection.values()) if self.advected else 0
        self.rotation = sim.rotation.bound(self.arena, offset) if sim.rotation is not None else None
        self.rotates = self.rotation is not None  # a plain bool for ti.static
        self.pair_force = self.arena.scratch("pair_force") if self.has_pairs else None
        # a frame's substeps in one kernel (frame()): one-stage methods whose N-ary forces are springs
        self.fuses = sim.integrator.fuses_substeps and all(hasattr(f, "table") for f in sim.pair_forces)
        self.spring_tables = tuple(f.arena.kernels for f in sim.pair_forces) if self.fuses else ()
        self.integrator = sim.integrator.fresh()
        self.integrator.bind(self)

    # ------------------------------------------------------------------ N-ary forces
    def accumulate_pair_forces(self, sim, x, v, everything: bool = False) -> None:
        """Fill pair_force (N per slot) with the simulation's explicit N-ary forces (or all) at (x, v)."""
        forces = sim.pair_forces if everything else sim.explicit_pairs
        for k, force in enumerate(forces):
            force.accumulate(x, v, self.pair_force, overwrite=k == 0)

    # ------------------------------------------------------------------ hooks
    @ti.func
    def local_terms(self, i, x, v, t):
        """(sum of local accelerations in m/s^2, sum of local forces in N) on slot i at (x, v, t)."""
        accel = ti.Vector([0.0, 0.0, 0.0])
        force = ti.Vector([0.0, 0.0, 0.0])
        for k in ti.static(range(len(self.accel_terms))):
            accel += self.accel_terms[k].accel(self.accel_views[k], i, x, v, t)
        for k in ti.static(range(len(self.force_terms))):
            force += self.force_terms[k].force(self.force_views[k], i, x, v, t)
        return accel, force

    @ti.func
    def acceleration(self, i, x, v, t):
        """Net acceleration (m/s^2) of slot i at (x, v, t) under the explicit forces; 0 if pinned."""
        accel, force = self.local_terms(i, x, v, t)
        if ti.static(self.has_explicit_pairs):
            force += self.pair_force[i]
        inv_m = self.arena.inv_mass[i]
        a = ti.Vector([0.0, 0.0, 0.0])
        if inv_m > 0.0:
            a = accel + inv_m * force
        return a

    @ti.func
    def affine(self, i, t):
        """(A m/s^2, k 1/s) with acceleration = A - k v on slot i (Exponential's view); 0 if pinned."""
        accel = ti.Vector([0.0, 0.0, 0.0])
        rate = 0.0
        force = ti.Vector([0.0, 0.0, 0.0])
        damping = 0.0
        for k in ti.static(range(len(self.accel_terms))):
            a, r = self.accel_terms[k].affine(self.accel_views[k], i, t)
            accel += a
            rate += r
        for k in ti.static(range(len(self.force_terms))):
            f, c = self.force_terms[k].affine(self.force_views[k], i, t)
            force += f
            damping += c
        inv_m = self.arena.inv_mass[i]
        total_accel = ti.Vector([0.0, 0.0, 0.0])
        total_rate = 0.0
        if inv_m > 0.0:
            total_accel = accel + inv_m * force
            total_rate = rate + inv_m * damping
        return total_accel, total_rate

    @ti.func
    def drift(self, i, x, v, t):
        """dx/dt of slot i (m/s): its velocity, or the flow velocity for advected tracers."""
        dxdt = v
        if ti.static(self.advected):
            dxdt = self.advection.velocity(self.flow_view, x, t)
        return dxdt

    @ti.func
    def commit(self, i, number, x_old, v_old, x_new, v_new, t, h, check):
        """Store slot i's new state, or keep the old one and tell the sentinel if it is not finite;
        then age the particle by h and retire it at the end of the first substep that reaches its
        life: age >= life - h/1000, so a particle is alive at time t exactly when t - birth < life,
        at any frame rate (the h/1000 absorbs the float shortfall of sums like 60 x (1/60) < 1, so
        a life of 1 s at 60 fps lasts exactly 60 steps)."""
        p = self.arena
        if ti.static(self.advected):
            v_new = self.advection.velocity(self.flow_view, x_new, t + h)
        # NaN persists, so one sum is tested on the frame's last substep only; each vector only when it fails
        # (two finite ones can overflow together). A bad particle gets its old state back (XPBD moved it in place).
        ok = True
        if check:
            ok = is_finite(x_new.sum() + v_new.sum())
        bad = 0
        if ok:  # the store is repeated below so that the fast path is one test
            p.pos[i] = x_new
            p.vel[i] = v_new
        else:
            bad = (0 if is_finite(x_new.sum()) else 1) + (0 if is_finite(v_new.sum()) else 2)
            if bad == 0:
                p.pos[i] = x_new
                p.vel[i] = v_new
            else:
                p.pos[i] = x_old
                p.vel[i] = v_old
        age = p.age[i] + h  # a load and a store: `+=` on a field is an atomic add, a locked loop on a CPU
        p.age[i] = age
        if age + 1e-3 * h >= p.life[i]:
            p.alive[i] = ti.u8(0)
            p.retired[i] = ti.u8(1)  # for the pool's harvest: the host learns of deaths, not of every slot
        elif bad != 0:
            self.flag_non_finite(i, number, bad)

    @ti.func
    def is_finite(self, value):
        return is_finite(value)

    @ti.func
    def flag_non_finite(self, i, number, field_bits):
        """Mark slot i as gone non-finite in field bits (1 pos, 2 vel, 4 rotation) for the sentinel."""
        self.arena.alive[i] |= ti.cast(field_bits << 1, ti.u8)
        ti.atomic_add(self.arena.flag_count[number], 1)

    # ------------------------------------------------------------------ a frame in one launch
    @ti.kernel
    def frame(
        self,
        base: ti.i32,
        n: ti.i32,
        number: ti.i32,
        h: float,
        times: ti.types.ndarray(),
        springs: ti.types.ndarray(),
        values: ti.types.ndarray(),
        harvest: ti.types.ndarray(),
        serial: ti.template(),
    ):
        """Every substep of a frame, substep k at time times[k]: each substep gathers the springs'
        forces (springs[f] = (first spring, count, first row) of the f-th Springs), advances every
        slot, then turns it (rotation); the last one tests for NaN/Inf. The same arithmetic as the
        per-substep kernels, in one launch instead of 2 per Springs + 1 (+ 1 rotating) per substep:
        for small pools, where launching is what a substep costs. Springs couple the slots, so
        their substeps run on one thread, one after another; without springs a slot's substeps
        depend on it alone, so each slot is taken through all of them in turn, on the thread pool
        unless serial (frame_serial). It loads the simulation's values first and harvests the
        pool's deaths last (fx.state.harvest)."""
        self.arena.copy_values(values)
        last = times.shape[0] - 1
        if ti.static(len(self.spring_tables) == 0):
            ti.loop_config(serialize=serial)
            for i in range(base, base + n):
                for k in range(times.shape[0]):
                    self.substep(i, number, h, times[k], k == last)
        else:
            ti.loop_config(serialize=True)
            for k in range(times.shape[0]):
                for f in ti.static(range(len(self.spring_tables))):
                    table = self.spring_tables[f]
                    for s in range(springs[f, 0], springs[f, 0] + springs[f, 1]):
                        table.spring_force[s] = table.force_of(self.arena, self.arena.pos, self.arena.vel, s)
                    for i in range(n):
                        if ti.static(f == 0):
                            self.pair_force[base + i] = table.gathered(springs[f, 0], springs[f, 2], i)
                        else:
                            self.pair_force[base + i] += table.gathered(springs[f, 0], springs[f, 2], i)
                for i in range(base, base + n):
                    self.substep(i, number, h, times[k], k == last)
        harvest_deaths(self.arena, base, n, number, True, harvest)

    @ti.func
    def substep(self, i, number, h, t, check):
        """Slot i advanced by h from time t, then turned (rotation)."""
        self.integrator.advance(self, i, number, h, t, check)
        if ti.static(self.rotates):
            self.rotation.rotate(self, i, number, h, t, check)

    # ------------------------------------------------------------------ the sentinel, inspection
    @ti.kernel
    def take_sentinel(self, base: ti.i32, n: ti.i32, number: ti.i32, serial: ti.template(), out: ti.types.ndarray()):
        """out = (flagged particles, smallest id * 8 + its field bits); flags are cleared."""
        p = self.arena
        out[0] = 0
        out[1] = ti.i64(9223372036854775807)  # int64 max: nothing flagged
        p.flag_count[number] = 0
        ti.loop_config(serialize=serial)
        for i in range(base, base + n):
            flags = ti.cast(p.alive[i], ti.i64) >> 1
            if flags != 0:
                ti.atomic_add(out[0], 1)
                ti.atomic_min(out[1], p.id[i] * 8 + flags)
                p.alive[i] = ti.u8(1)

    @ti.kernel
    def net_force(self, base: ti.i32, t: float, serial: ti.template(), out: ti.types.ndarray()):
        """out[k] = m a + sum of forces (N) on slot base + k, pair forces included."""
        p = self.arena
        ti.loop_config(serialize=serial)  # small pools: a thread pool costs more than it saves
        for k in range(out.shape[0]):
            i = base + k
            accel, force = self.local_terms(i, p.pos[i], p.vel[i], t)
            if ti.static(self.has_pairs):
                force += self.pair_force[i]
            net = p.mass[i] * accel + force
            for c in ti.static(range(3)):
                out[k, c] = net[c]
