"""Springs: the N-ary force (kind 4 of docs/design.md's Forces), damped along the spring.

For a spring between particles i and j with dx = x_i - x_j, L = |dx|, d = dx / L, dv = v_i - v_j:

    f_i = -ks (L - r) d - kd (dv . d) d  [N],   f_j = -f_i

ks: N/m, stiffness (>= 0; 0 is a dashpot alone); kd: kg/s, dashpot along the spring (>= 0); r: m,
rest length (>= 0).
A stretched spring (L > r) pulls its ends together, a compressed one pushes them apart.
A zero-rest-length spring is written f_i = -ks dx - kd (dv . d) d, which needs no direction.
Coincident ends (L < 1e-9 m) have no direction: the elastic part of an r > 0 spring and the
dashpot are then zero, never NaN. A spring whose end has retired (age >= life) goes slack for
good: it remembers its ends' ids, so a new particle in a reused slot is never pulled by it.

Each spring's force is computed once, in a per-spring pass, then every particle gathers the forces
of its springs through a neighbour table (CSR, in spring order): no float atomics, so the sum order
and the result are the same on any thread count, and f_j = -f_i holds bit for bit.

Rates (Gershgorin): omega_max^2 <= max_i (1/m_i) (sum_s ks_s + sum_{s, other end free} ks_s),
gamma <= max_i (1/m_i) (sum_s kd_s + sum_{s, other end free} kd_s), for free particles i.
"""

import math
import weakref

import numpy as np
import taichi as ti

from fx import validate, vec3
from fx.arena import Ranges
from fx.errors import ParameterError
from fx.forces.base import PairForce, Rates

MIN_LENGTH = 1e-9  # m; shorter springs are treated as coincident (no direction)


_SPRING_ARENAS: dict = {}  # precision -> [SpringArena, ...]
FIRST_SPRINGS = 1 << 15  # spring slots (and rows, and twice the entries) in the first arena


class SpringArena:
    """The Taichi fields of every Springs of a process (state), so that their kernels compile once:
    per spring its ends (global particle slots and ids), rest length, ks, kd (also in float64 for the
    rates), its force, and XPBD's multiplier and color order; per particle row a neighbour-table
    offset, and per end an entry (2 s, or 2 s + 1 for end b, s the spring's own index)."""

    def __init__(self, springs: int, rows: int, real):
        self.real = real
        self.springs, self.rows, self.entries_size = Ranges(springs), Ranges(rows), Ranges(2 * springs)
        self.kernels = _SpringKernels(springs, rows, real)

    def take(self, count: int, rows: int):
        """(spring start, row start, entry start), or None when this arena is full."""
        taken = self.springs.take(count), self.rows.take(rows + 1), self.entries_size.take(2 * count)
        if None in taken:
            for ranges, start, length in zip(
                (self.springs, self.rows, self.entries_size), taken, (count, rows + 1, 2 * count)
            ):
                if start is not None:
                    ranges.give_back(start, length)
            return None
        return taken

    def give_back(self, taken, count: int, rows: int) -> None:
        for ranges, start, length in zip(
            (self.springs, self.rows, self.entries_size), taken, (count, rows + 1, 2 * count)
        ):
            ranges.give_back(start, length)


def _spring_arena(count: int, rows: int, real):
    arenas = _SPRING_ARENAS.setdefault(str(real), [])
    for arena in arenas:
        taken = arena.take(count, rows)
        if taken is not None:
            return arena, taken
    largest = max((a.springs.size for a in arenas), default=0)
    size = max(FIRST_SPRINGS, 2 * largest, 1 << (max(count, rows + 1) - 1).bit_length())
    arena = SpringArena(size, size, real)
    arenas.append(arena)
    return arena, arena.take(count, rows)


@ti.data_oriented
class _SpringKernels:
    """The fields and kernels of a SpringArena (see there)."""

    def __init__(self, springs: int, rows: int, real):
        self.end_a, self.end_b = ti.field(ti.i32, springs), ti.field(ti.i32, springs)
        self.id_a, self.id_b = ti.field(ti.i64, springs), ti.field(ti.i64, springs)
        self.rest_length, self.stiffness, self.damping = (ti.field(real, springs) for _ in range(3))
        self.ks_f64, self.kd_f64 = ti.field(ti.f64, springs), ti.field(ti.f64, springs)
        self.spring_force = ti.Vector.field(3, real, springs)
        self.lam = ti.field(real, springs)  # XPBD's multipliers
        self.order = ti.field(ti.i32, springs)  # XPBD's sweep order (by color), the springs' own indices
        self.offsets = ti.field(ti.i32, rows)
        self.entries = ti.field(ti.i32, 2 * springs)

    @ti.kernel
    def load(
        self,
        s0: ti.i32,
        r0: ti.i32,
        e0: ti.i32,
        a: ti.types.ndarray(),
        b: ti.types.ndarray(),
        id_a: ti.types.ndarray(),
        id_b: ti.types.ndarray(),
        rest: ti.types.ndarray(),
        ks: ti.types.ndarray(),
        kd: ti.types.ndarray(),
        ks_f64: ti.types.ndarray(),
        kd_f64: ti.types.ndarray(),
        offsets: ti.types.ndarray(),
        entries: ti.types.ndarray(),
        order: ti.types.ndarray(),
    ):
        """One Springs' tables in one kernel."""
        for k in range(a.shape[0]):
            s = s0 + k
            self.end_a[s], self.end_b[s], self.id_a[s], self.id_b[s] = a[k], b[k], id_a[k], id_b[k]
            self.rest_length[s], self.stiffness[s], self.damping[s] = rest[k], ks[k], kd[k]
            self.ks_f64[s], self.kd_f64[s] = ks_f64[k], kd_f64[k]
            self.order[s] = order[k]
        for k in range(offsets.shape[0]):
            self.offsets[r0 + k] = e0 + offsets[k]
        for k in range(entries.shape[0]):
            self.entries[e0 + k] = entries[k]

    @ti.func
    def active(self, p: ti.template(), s):
        """Whether both ends of spring s are the live particles it was made for."""
        i, j = self.end_a[s], self.end_b[s]
        return p.alive[i] and p.alive[j] and p.id[i] == self.id_a[s] and p.id[j] == self.id_b[s]

    @ti.func
    def force_of(self, p: ti.template(), x: ti.template(), v: ti.template(), s):
        """The force (N) spring s puts on its end a at positions x and velocities v (the module
        docstring's f_i; 0 when it is slack for good or its ends coincide)."""
        i, j = self.end_a[s], self.end_b[s]
        dx = x[i] - x[j]
        length = vec3.norm(dx)
        f = ti.Vector([0.0, 0.0, 0.0])
        if self.active(p, s):
            if self.rest_length[s] == 0.0:
                f = -self.stiffness[s] * dx
            if length > MIN_LENGTH:
                d = dx / length
                if self.rest_length[s] > 0.0:
                    f = -self.stiffness[s] * (length - self.rest_length[s]) * d
                f -= self.damping[s] * vec3.dot(v[i] - v[j], d) * d
        return f

    @ti.func
    def gathered(self, s0, r0, i):
        """The sum (N) of the forces of slot i's springs, in spring order: +f where it is end a, -f at end b."""
        total = ti.Vector([0.0, 0.0, 0.0])
        for e in range(self.offsets[r0 + i], self.offsets[r0 + i + 1]):
            code = self.entries[e]
            f = self.spring_force[s0 + (code >> 1)]
            total += f if (code & 1) == 0 else -f
        return total

    @ti.kernel
    def compute(
        self, p: ti.template(), x: ti.template(), v: ti.template(), s0: ti.i32, count: ti.i32, serial: ti.template()
    ):
        ti.loop_config(serialize=serial)
        for s in range(s0, s0 + count):
            self.spring_force[s] = self.force_of(p, x, v, s)

    @ti.kernel
    def gather(
        self,
        out: ti.template(),
        s0: ti.i32,
        r0: ti.i32,
        rows: ti.i32,
        base: ti.i32,
        serial: ti.template(),
        overwrite: ti.template(),
    ):
        ti.loop_config(serialize=serial)
        for i in range(rows):
            if ti.static(overwrite):
                out[base + i] = self.gathered(s0, r0, i)
            else:
                out[base + i] += self.gathered(s0, r0, i)

    @ti.kernel
    def gershgorin(
        self,
        p: ti.template(),
        s0: ti.i32,
        r0: ti.i32,
        rows: ti.i32,
        base: ti.i32,
        serial: ti.template(),
        out: ti.types.ndarray(),
    ):
        """out = (max_i (1/m_i) sum_s w_s ks_s, the same with kd) over the active springs s of slot i,
        w_s = 2 when the other end is free, else 1 (the module docstring's bound), in float64. Each
        row adds its springs where it is end a, then where it is end b, each in spring order."""
        out[0] = 0.0
        out[1] = 0.0
        ti.loop_config(serialize=serial)
        for i in range(rows):
            row_ks, row_kd = ti.f64(0.0), ti.f64(0.0)
            for end in ti.static(range(2)):
                for e in range(self.offsets[r0 + i], self.offsets[r0 + i + 1]):
                    code = self.entries[e]
                    spring = s0 + (code >> 1)
                    if (code & 1) == end and self.active(p, spring):
                        other = self.end_b[spring] if ti.static(end == 0) else self.end_a[spring]
                        weight = ti.f64(2.0) if p.inv_mass[other] > 0.0 else ti.f64(1.0)
                        row_ks += weight * self.ks_f64[spring]
                        row_kd += weight * self.kd_f64[spring]
            inv_m = ti.cast(p.inv_mass[base + i], ti.f64)
            ti.atomic_max(out[0], inv_m * row_ks)
            ti.atomic_max(out[1], inv_m * row_kd)

    @ti.kernel
    def clear_multipliers(self, s0: ti.i32, count: ti.i32):
        for s in range(s0, s0 + count):
            self.lam[s] = 0.0

    @ti.kernel
    def project(
        self,
        p: ti.template(),
        prev_x: ti.template(),
        s0: ti.i32,
        start: ti.i32,
        end: ti.i32,
        h: float,
        serial: ti.template(),
    ):
        """XPBD's projection of the springs s0 + order[s0 + k], k in [start, end) (one color)."""
        ti.loop_config(serialize=serial)
        for k in range(start, end):
            s = s0 + self.order[s0 + k]
            i, j = self.end_a[s], self.end_b[s]
            wi, wj = p.inv_mass[i], p.inv_mass[j]
            dx = p.pos[i] - p.pos[j]
            length = vec3.norm(dx)
            ks = self.stiffness[s]
            if self.active(p, s) and wi + wj > 0.0 and length > MIN_LENGTH and ks > 0.0:
                n = dx / length
                alpha = 1.0 / (ks * h * h)
                gamma = self.damping[s] / (ks * h)
                moved = (p.pos[i] - prev_x[i]) - (p.pos[j] - prev_x[j])
                c = length - self.rest_length[s]
                dlam = (-c - alpha * self.lam[s] - gamma * vec3.dot(n, moved)) / ((1.0 + gamma) * (wi + wj) + alpha)
                p.pos[i] += wi * dlam * n
                p.pos[j] -= wj * dlam * n
                self.lam[s] += dlam


class Springs(PairForce):
    """Damped springs between pairs of particles (parameters; tables are built by bind()).

    pairs: (S, 2) particle ids; rest: m, scalar or (S,); ks: N/m, scalar or (S,); kd: kg/s,
    scalar or (S,).
    Once bound to a pool: slot_pairs, (S, 2) int32, the pool's slots of each spring's ends (fixed:
    a spring follows the particles it was made for), and its tables in the process's SpringArena
    (its springs at `start` .. start + count - 1; colors, XPBD's sweep, in `colors`).
    """

    def __init__(self, pairs, rest=1.0, ks=1.0, kd=0.0):
        try:
            pairs = np.asarray(pairs)
        except (TypeError, ValueError):
            pairs = None
        if pairs is None or pairs.ndim != 2 or pairs.shape[1] != 2 or pairs.shape[0] < 1:
            shape = None if pairs is None else pairs.shape
            raise ParameterError(f"pairs has shape {shape}; allowed: integer particle ids of shape (S, 2), S >= 1")
        if pairs.dtype.kind not in "iu" or pairs.min() < 0 or pairs.max() >= 2**63:
            raise ParameterError(
                f"pairs has dtype {pairs.dtype} or ids out of range; allowed: particle ids, integers >= 0"
            )
        if np.any(pairs[:, 0] == pairs[:, 1]):
            k = int(np.flatnonzero(pairs[:, 0] == pairs[:, 1])[0])
            raise ParameterError(
                f"pairs[{k}]={pairs[k].tolist()} joins a particle to itself; allowed: two different ids"
            )
        self.pairs = pairs.astype(np.int64)
        count = len(self.pairs)
        self.rest = validate.per_item("rest", rest, count, low=0.0)
        self.ks = validate.per_item("ks", ks, count, low=0.0)
        self.kd = validate.per_item("kd", kd, count, low=0.0)
        self.particles = None

    @property
    def count(self) -> int:
        return len(self.pairs)

    def __repr__(self) -> str:
        def span(values):
            low, high = float(values.min()), float(values.max())
            return f"{low:g}" if low == high else f"{low:g}..{high:g}"

        return f"Springs({self.count} springs, rest={span(self.rest)}, ks={span(self.ks)}, kd={span(self.kd)})"

    def bind(self, particles) -> None:
        if self.particles is not None:
            if self.particles is not particles:
                raise ParameterError("these Springs are already bound to another Particles pool; make a new Springs")
            return
        a = particles.slots_of(self.pairs[:, 0], name="pairs")
        b = particles.slots_of(self.pairs[:, 1], name="pairs")
        self.particles = particles
        self.base = particles.base  # tables hold the pool's own slots; kernels add this for the arena's
        self.slot_pairs = np.stack([a, b], axis=1)
        count, rows = self.count, particles.capacity
        self.arena, taken = _spring_arena(count, rows, particles.real)
        self.start, self.row_start, self.entry_start = taken
        weakref.finalize(self, self.arena.give_back, taken, count, rows)
        # CSR neighbour table: entries of slot i are 2*s (i is end a of spring s) or 2*s + 1 (end b)
        slots = np.concatenate([a, b])
        codes = np.concatenate([2 * np.arange(count), 2 * np.arange(count) + 1]).astype(np.int32)
        offsets = np.zeros(rows + 1, dtype=np.int32)
        np.add.at(offsets, slots + 1, 1)
        order, self.colors = color_springs(self.slot_pairs)
        np_real = particles.numpy_real
        self.arena.kernels.load(
            self.start,
            self.row_start,
            self.entry_start,
            (a + self.base).astype(np.int32),
            (b + self.base).astype(np.int32),
            self.pairs[:, 0].copy(),
            self.pairs[:, 1].copy(),
            self.rest.astype(np_real),
            self.ks.astype(np_real),
            self.kd.astype(np_real),
            self.ks.astype(np.float64),
            self.kd.astype(np.float64),
            np.cumsum(offsets).astype(np.int32),
            codes[np.lexsort((codes, slots))],
            order,
        )

    def structure(self) -> tuple:
        # a step program that fuses substeps reads this arena's tables
        return (type(self), id(getattr(self, "arena", None)))

    def table(self) -> tuple:
        """(first spring, count, first row) of its tables in its SpringArena, for fused substeps."""
        return (self.start, self.count, self.row_start)

    def accumulate(self, x, v, out, overwrite: bool = False) -> None:
        p, k = self.particles, self.arena.kernels
        k.compute(p.arena, x, v, self.start, self.count, p.serial)
        k.gather(out, self.start, self.row_start, p.capacity, self.base, p.serial, overwrite)

    def rates(self, particles) -> Rates:
        self.bind(particles)
        maxima = np.zeros(2, np.float64)
        p = self.particles
        self.arena.kernels.gershgorin(p.arena, self.start, self.row_start, p.capacity, self.base, p.serial, maxima)
        return Rates(omega=math.sqrt(float(maxima[0])), gamma=float(maxima[1]))


def color_springs(slots: np.ndarray):
    """Greedy coloring of springs (rows of slot pairs) so no two of a color share a particle.

    Returns the spring indices sorted by color (then index) and the (start, end) span of each
    color. A chain gets 2 colors; a node of degree d forces at least d.
    """
    color_of = np.empty(len(slots), dtype=np.int64)
    used: dict[int, set] = {}
    for s, (i, j) in enumerate(slots.tolist()):
        taken = used.get(i, set()) | used.get(j, set())
        color = 0
        while color in taken:
            color += 1
        color_of[s] = color
        used.setdefault(i, set()).add(color)
        used.setdefault(j, set()).add(color)
    order = np.lexsort((np.arange(len(slots)), color_of)).astype(np.int32)
    counts = np.bincount(color_of)
    ends = np.cumsum(counts)
    spans = [(int(e - c), int(e)) for c, e in zip(counts, ends)]
    return order, spans
