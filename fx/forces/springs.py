"""Springs: the N-ary force of the notes (force type 4), damped along the spring.

For a spring between particles i and j with dx = x_i - x_j, L = |dx|, d = dx / L, dv = v_i - v_j:

    f_i = -ks (L - r) d - kd (dv . d) d  [N],   f_j = -f_i

ks: N/m, stiffness (> 0); kd: kg/s, dashpot along the spring (>= 0); r: m, rest length (>= 0).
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

import numpy as np
import taichi as ti

from fx import validate
from fx.errors import ParameterError
from fx.forces.base import PairForce, Rates

MIN_LENGTH = 1e-9  # m; shorter springs are treated as coincident (no direction)


@ti.data_oriented
class Springs(PairForce):
    """Damped springs between pairs of particles (parameters; tables are built by bind()).

    pairs: (S, 2) particle ids; rest: m, scalar or (S,); ks: N/m, scalar or (S,); kd: kg/s,
    scalar or (S,).
    Once bound to a pool: slot_pairs, (S, 2) int32, the slots of each spring's ends (fixed: a
    spring follows the particles it was made for), and per-spring Taichi fields end_a, end_b
    (slots), id_a, id_b (particle ids), rest_length (m), stiffness (ks, N/m), damping (kd, kg/s).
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
        self.ks = validate.per_item("ks", ks, count, low=0.0, low_open=True)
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
        count, real = self.count, particles.real
        self.end_a = ti.field(ti.i32, count)
        self.end_b = ti.field(ti.i32, count)
        self.id_a = ti.field(ti.i64, count)
        self.id_b = ti.field(ti.i64, count)
        self.rest_length = ti.field(real, count)
        self.stiffness = ti.field(real, count)
        self.damping = ti.field(real, count)
        self.spring_force = ti.Vector.field(3, real, count)
        # ks and kd as given (float64) for rates(), which bounds the stability in float64 at any precision
        self._ks_f64 = ti.field(ti.f64, count)
        self._kd_f64 = ti.field(ti.f64, count)

        # CSR neighbour table: entries of slot i are 2*s (i is end a of spring s) or 2*s + 1 (end b)
        slots = np.concatenate([a, b])
        codes = np.concatenate([2 * np.arange(count), 2 * np.arange(count) + 1]).astype(np.int32)
        order = np.lexsort((codes, slots))
        offsets = np.zeros(particles.capacity + 1, dtype=np.int32)
        np.add.at(offsets, slots + 1, 1)
        self.offsets = ti.field(ti.i32, particles.capacity + 1)
        self.entries = ti.field(ti.i32, 2 * count)
        np_real = np.float64 if real == ti.f64 else np.float32
        self._load(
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
            codes[order],
        )

    @ti.kernel
    def _load(
        self,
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
    ):
        """All of bind()'s tables in one kernel (one compilation instead of eleven)."""
        for s in range(self.count):
            self.end_a[s], self.end_b[s], self.id_a[s], self.id_b[s] = a[s], b[s], id_a[s], id_b[s]
            self.rest_length[s], self.stiffness[s], self.damping[s] = rest[s], ks[s], kd[s]
            self._ks_f64[s], self._kd_f64[s] = ks_f64[s], kd_f64[s]
        for i in range(offsets.shape[0]):
            self.offsets[i] = offsets[i]
        for e in range(entries.shape[0]):
            self.entries[e] = entries[e]

    @ti.func
    def active(self, s):
        """Whether both ends of spring s are the live particles it was made for."""
        p = self.particles
        i, j = self.end_a[s], self.end_b[s]
        return p.alive[i] and p.alive[j] and p.id[i] == self.id_a[s] and p.id[j] == self.id_b[s]

    @ti.kernel
    def _compute(self, x: ti.template(), v: ti.template()):
        ti.loop_config(serialize=self.particles.serial)
        for s in range(self.count):
            i, j = self.end_a[s], self.end_b[s]
            dx = x[i] - x[j]
            length = dx.norm()
            f = ti.Vector([0.0, 0.0, 0.0])
            if self.active(s):
                if self.rest_length[s] == 0.0:
                    f = -self.stiffness[s] * dx
                if length > MIN_LENGTH:
                    d = dx / length
                    if self.rest_length[s] > 0.0:
                        f = -self.stiffness[s] * (length - self.rest_length[s]) * d
                    f -= self.damping[s] * (v[i] - v[j]).dot(d) * d
            self.spring_force[s] = f

    @ti.kernel
    def _gather(self, out: ti.template(), overwrite: ti.template()):
        ti.loop_config(serialize=self.particles.serial)
        for i in range(self.offsets.shape[0] - 1):
            total = ti.Vector([0.0, 0.0, 0.0])
            for e in range(self.offsets[i], self.offsets[i + 1]):
                code = self.entries[e]
                f = self.spring_force[code >> 1]
                total += f if (code & 1) == 0 else -f
            if ti.static(overwrite):
                out[self.base + i] = total
            else:
                out[self.base + i] += total

    def accumulate(self, x, v, out, overwrite: bool = False) -> None:
        self._compute(x, v)
        self._gather(out, overwrite)

    def rates(self, particles) -> Rates:
        self.bind(particles)
        maxima = np.zeros(2, np.float64)
        self._gershgorin(maxima)
        return Rates(omega=math.sqrt(float(maxima[0])), gamma=float(maxima[1]))

    @ti.kernel
    def _gershgorin(self, out: ti.types.ndarray()):
        """out = (max_i (1/m_i) sum_s w_s ks_s, the same with kd) over the active springs s of slot i,
        w_s = 2 when the other end is free, else 1 (the module docstring's bound), in float64. Each
        row adds its springs where it is end a, then where it is end b, each in spring order."""
        p = self.particles
        out[0] = 0.0
        out[1] = 0.0
        ti.loop_config(serialize=p.serial)
        for i in range(self.offsets.shape[0] - 1):
            row_ks, row_kd = ti.f64(0.0), ti.f64(0.0)
            for end in ti.static(range(2)):
                for e in range(self.offsets[i], self.offsets[i + 1]):
                    code = self.entries[e]
                    spring = code >> 1
                    if (code & 1) == end and self.active(spring):
                        other = self.end_b[spring] if ti.static(end == 0) else self.end_a[spring]
                        weight = ti.f64(2.0) if p.inv_mass[other] > 0.0 else ti.f64(1.0)
                        row_ks += weight * self._ks_f64[spring]
                        row_kd += weight * self._kd_f64[spring]
            inv_m = ti.cast(p.inv_mass[self.base + i], ti.f64)
            ti.atomic_max(out[0], inv_m * row_ks)
            ti.atomic_max(out[1], inv_m * row_kd)
