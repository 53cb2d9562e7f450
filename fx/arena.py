"""Arenas: the Taichi fields that hold many particle pools (state), and where each pool lives.

Taichi compiles a kernel again for every field it touches and never frees a field before its
runtime ends (a process holds at most 512 groups of fields). So pools do not own fields: every
pool with the same optional columns lives in a range of one shared arena, and kernels take the
arena (compiled once per arena) and the pool's range as run-time arguments. A new scene then
compiles nothing and allocates no field when its pools fit where an old scene's were; a pool is
given back to its arena when it is no longer used.

An arena of `size` slots holds every core column (pos, vel, mass, inv_mass, age, life, alive, id)
and the optional columns of its kind, one field each, indexed by global slot (base + slot), and
one sentinel counter per pool. A pool that fits in no arena of its kind gets a new one, at least
twice the largest of that kind: so a process makes few arenas, and compiles its kernels a few times.
"""

import weakref

import numpy as np
import taichi as ti

from fx.errors import ParameterError

# name -> (components, default value, meaning and unit)
OPTIONAL_COLUMNS = {
    "color": (3, (1.0, 1.0, 1.0), "linear RGB, unitless, may exceed 1 for HDR (what is drawn)"),
    "tint": (3, (1.0, 1.0, 1.0), "linear RGB the particle was born with (colour-over-life multiplies it)"),
    "size": (1, 0.01, "radius, m (what is drawn)"),
    "birth_size": (1, 0.01, "radius at birth, m (size-over-life multiplies it)"),
    "orientation": (4, (1.0, 0.0, 0.0, 0.0), "unit quaternion (w, x, y, z), body to world"),
    "angvel": (3, (0.0, 0.0, 0.0), "angular velocity, rad/s, body frame"),
    "coupling": (1, 1.0, "unitless in [0, 1]: the particle's share of a per-particle Wind's coupling"),
}

ALIVE = 1  # bit 0 of a slot's alive byte; bits 1-3 are the sentinel's non-finite flags (pos, vel, rotation)
CORE_REALS = 10  # pos (3), vel (3), mass, inv_mass, age, life: the reals of a row before its optional columns
FIRST_SIZE = 1 << 17  # slots in the first arena of a kind: every preset at its defaults fits
MAX_POOLS = 4096  # pools one arena holds at once (its sentinel counters)
VALUES = 8192  # reals in an arena's value table: the run-time values of whatever steps or draws next


class Ranges:
    """A first-fit allocator of ranges in [0, size) (state): free ranges kept sorted and merged."""

    def __init__(self, size: int):
        self.size = size
        self._free = [(0, size)]  # (start, length), sorted and never touching

    def room(self) -> int:
        """The longest free range."""
        return max((length for _, length in self._free), default=0)

    def used(self) -> int:
        return self.size - sum(length for _, length in self._free)

    def take(self, length: int):
        """The start of a new range of `length`, or None when none is free."""
        for k, (start, free) in enumerate(self._free):
            if free >= length:
                self._free[k : k + 1] = [(start + length, free - length)] if free > length else []
                return start
        return None

    def give_back(self, start: int, length: int) -> None:
        self._free.append((start, length))
        self._free.sort()
        merged = []
        for begin, free in self._free:
            if merged and merged[-1][0] + merged[-1][1] == begin:
                merged[-1] = (merged[-1][0], merged[-1][1] + free)
            else:
                merged.append((begin, free))
        self._free = merged


@ti.data_oriented
class Arena:
    """Fields for `size` slots of one kind of pool (state), and a first-fit allocator of ranges."""

    def __init__(self, columns: tuple, size: int, real):
        # slots: the slot count (an optional column called size would shadow an attribute `size`)
        self.columns, self.slots, self.real = columns, size, real
        self.pos = ti.Vector.field(3, real, size)
        self.vel = ti.Vector.field(3, real, size)
        self.mass = ti.field(real, size)
        self.inv_mass = ti.field(real, size)
        self.age = ti.field(real, size)
        self.life = ti.field(real, size)
        self.alive = ti.field(ti.u8, size)
        self.id = ti.field(ti.i64, size)
        # 1 where a kernel retired the slot's particle since its pool last harvested (Particles.harvest)
        self.retired = ti.field(ti.u8, size)
        # per pool: non-finite events flagged in its alive bytes since its sentinel last read them
        self.flag_count = ti.field(ti.i32, MAX_POOLS)
        self.extra = {}
        for name in columns:
            width = OPTIONAL_COLUMNS[name][0]
            self.extra[name] = ti.field(real, size) if width == 1 else ti.Vector.field(width, real, size)
            setattr(self, name, self.extra[name])  # arena.color etc., for kernels
        # a row of reals, as fx.state's row kernels pack one particle: the CORE_REALS, then each optional column
        self.extra_fields = tuple(self.extra[name] for name in columns)
        self.extra_widths = tuple(OPTIONAL_COLUMNS[name][0] for name in columns)
        self.extra_offsets = tuple(CORE_REALS + sum(self.extra_widths[:k]) for k in range(len(columns)))
        self.row_width = CORE_REALS + sum(self.extra_widths)
        self.row_offsets = dict(zip(columns, self.extra_offsets))
        # the values of the forces (or look) about to run: kernels shared by many simulations read
        # them here, each loading its own just before it launches (see ValueView)
        self.values = ti.field(real, VALUES)
        self._loaded = None
        self._scratch = {}
        self._ranges = Ranges(size)
        self._pool_numbers = list(range(MAX_POOLS - 1, -1, -1))

    def load_values(self, values) -> None:
        """Put `values` at the start of the value table (nothing to do when they are there already)."""
        values = np.asarray(values, dtype=np.float64 if self.real == ti.f64 else np.float32)
        if self._loaded is not None and values.shape == self._loaded.shape and np.array_equal(values, self._loaded):
            return
        if len(values) > VALUES:
            raise ParameterError(f"{len(values)} run-time values do not fit an arena's table of {VALUES}")
        self._load_values(values)
        self._loaded = values.copy()

    @ti.kernel
    def _load_values(self, values: ti.types.ndarray()):
        self.copy_values(values)

    def staged(self, values) -> np.ndarray:
        """`values` as the argument of a kernel that copies them into the table itself (copy_values)
        before its work: one launch instead of two. The table holds them after that launch."""
        values = np.asarray(values, dtype=np.float64 if self.real == ti.f64 else np.float32)
        if len(values) > VALUES:
            raise ParameterError(f"{len(values)} run-time values do not fit an arena's table of {VALUES}")
        self._loaded = values
        return values

    @ti.func
    def copy_values(self, values: ti.template()):
        ti.loop_config(serialize=True)  # a few dozen numbers: no thread pool
        for k in range(values.shape[0]):
            self.values[k] = values[k]

    def scratch(self, name: str, width: int = 3):
        """An arena-sized buffer, one per name, made on first use: integrators' stages and the N-ary
        force buffer, indexed like the columns (one simulation steps at a time, so they share it)."""
        if name not in self._scratch:
            self._scratch[name] = (
                ti.Vector.field(width, self.real, self.slots) if width > 1 else ti.field(self.real, self.slots)
            )
        return self._scratch[name]

    def room(self) -> int:
        """The longest free range, in slots."""
        return self._ranges.room() if self._pool_numbers else 0

    def used(self) -> int:
        """Slots held by pools."""
        return self._ranges.used()

    def take(self, capacity: int):
        """(base, pool number) of a new range of `capacity` slots, or None when none is free;
        the range is cleared (free, id 0) so it holds no particle of an earlier pool."""
        if not self._pool_numbers:
            return None
        start = self._ranges.take(capacity)
        if start is None:
            return None
        number = self._pool_numbers.pop()
        self._clear(start, capacity, number)
        return start, number

    def give_back(self, base: int, capacity: int, number: int) -> None:
        """Free the range [base, base + capacity) and the pool number."""
        self._ranges.give_back(base, capacity)
        self._pool_numbers.append(number)

    @ti.kernel
    def _clear(self, base: ti.i32, n: ti.i32, number: ti.i32):
        for i in range(base, base + n):
            self.alive[i] = ti.u8(0)
            self.id[i] = ti.i64(0)
            self.retired[i] = ti.u8(0)
        self.flag_count[number] = 0


_ARENAS: dict = {}  # (columns, precision) -> [Arena, ...]: the process's arenas, made on demand


def place(columns: tuple, capacity: int, real):
    """(arena, base, pool number) for a new pool: in an arena of its kind with room, else a new one."""
    kind = (tuple(sorted(columns)), str(real))
    arenas = _ARENAS.setdefault(kind, [])
    for arena in arenas:
        if arena.room() >= capacity:
            taken = arena.take(capacity)
            if taken is not None:
                return (arena, *taken)
    size = max(FIRST_SIZE, 2 * max((a.slots for a in arenas), default=0), 1 << (capacity - 1).bit_length())
    arena = Arena(kind[0], size, real)
    arenas.append(arena)
    return (arena, *arena.take(capacity))


def release_when_unused(pool, arena: Arena, base: int, capacity: int, number: int) -> None:
    """Give the pool's range back to its arena once the pool object is garbage-collected."""
    weakref.finalize(pool, arena.give_back, base, capacity, number)


def arena_count() -> int:
    """How many arenas this process has made (each is one group of fields)."""
    return sum(len(arenas) for arenas in _ARENAS.values())


def slots_in_use() -> int:
    """Slots held by live pools, over every arena (for tests of memory staying flat)."""
    return sum(arena.used() for arenas in _ARENAS.values() for arena in arenas)


@ti.data_oriented
class ValueView:
    """Where a force's (or look's) values sit in its arena's table (parameters): from `offset` on.
    Hooks read p.s(k), one real, and p.v3(k), three from the k-th on; p.arena holds the columns."""

    def __init__(self, arena: Arena, offset: int):
        self.arena, self.table, self.offset = arena, arena.values, offset

    @ti.func
    def s(self, k):
        return self.table[self.offset + k]

    @ti.func
    def v3(self, k):
        o = self.offset + k
        return ti.Vector([self.table[o], self.table[o + 1], self.table[o + 2]])
