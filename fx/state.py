"""Particles: the time-varying state of a particle pool, as SoA Taichi fields.

State only: no parameters, no stepping. A pool has a fixed capacity; each slot holds one particle
or is free. Its columns are a range of the fields of a shared fx.arena.Arena: slot k of the pool
is global slot base + k of the arena's fields (kernels index those; the Python API takes the
pool's own slots 0..capacity-1). Columns, shape (capacity,) or (capacity, k):

    pos:      (capacity, 3) m, world frame
    vel:      (capacity, 3) m/s, world frame
    mass:     (capacity,) kg, > 0 (kept for pinned particles too, so forces() can report m*g)
    inv_mass: (capacity,) 1/kg; 0 = pinned: forces do not change its velocity (infinite inertia),
              so it moves at its own velocity, and stays put when that is zero
    age:      (capacity,) s since the particle was added
    life:     (capacity,) s; the particle is retired once age >= life (inf = never)
    alive:    (capacity,) u8, 1 while the slot holds a live particle (higher bits: the sentinel's flags)
    id:       (capacity,) i64, spawn index, unique over the pool's history

with a sentinel counter (the arena's flag_count[number]: the non-finite events flagged since a
simulation's sentinel last read them), and the optional columns a scene asks for: see
OPTIONAL_COLUMNS. Pools asking for the same optional columns share an arena.
"""

import numpy as np
import taichi as ti

from fx import arena as arenas
from fx import memory, validate, vec3
from fx.arena import ALIVE, CORE_REALS, OPTIONAL_COLUMNS
from fx.errors import CapacityError, ParameterError
from fx.runtime import ensure_init

CORE_COLUMNS = ("pos", "vel", "mass", "inv_mass", "age", "life", "alive", "id")
# the columns the forces' rates read (masses and which particles are live): changing one bumps version
RATE_COLUMNS = frozenset({"mass", "inv_mass", "alive", "id"})
MAX_CAPACITY = 2**31 - 1
# Below this capacity kernels loop on one thread: starting the thread pool costs more than the loop (same results).
SERIAL_BELOW = 8192


def bytes_per_particle(columns=(), precision: str = "f32") -> int:
    """An estimate of the memory one particle slot takes: its fields, and as much again for the
    integrators' stage buffers, neighbour tables and the host copies taken while emitting."""
    real = 8 if precision == "f64" else 4
    floats = 3 + 3 + 4 + sum(OPTIONAL_COLUMNS[name][0] for name in columns)  # pos, vel, mass, inv_mass, age, life
    return 2 * (floats * real + 1 + 8)  # + alive (u8) and id (i64)


def few(slots) -> bool:
    """Whether a kernel over these slots should run on one thread: below SERIAL_BELOW of them, waking
    the thread pool costs more than their work (measured: 0.26 ms to write one slot of a large pool)."""
    return len(slots) < SERIAL_BELOW


# iterations: Taichi's CPU backend hands each thread a block of a parallel loop at least this long (so a loop of
# no more runs on one thread)
THREAD_BLOCK = 512


def frame_serial(capacity: int, floor: int) -> bool:
    """Whether a frame fused into one launch, each slot taken through its substeps by one thread,
    should run all on one thread: below SERIAL_BELOW slot-substeps at the simulation's substep floor
    (the same crossover as `few`), or within one of Taichi's thread blocks (waking the thread pool
    would buy nothing). The floor, like the capacity, is structure: automatic substeps above it
    change with values, so they do not choose (the other choice would be another kernel to compile)."""
    return capacity <= THREAD_BLOCK or capacity * floor < SERIAL_BELOW


@ti.kernel
def _scatter_vector(
    column: ti.template(), base: ti.i32, serial: ti.template(), slots: ti.types.ndarray(), values: ti.types.ndarray()
):
    ti.loop_config(serialize=serial)
    for k in range(slots.shape[0]):
        for c in ti.static(range(column.n)):
            column[base + slots[k]][c] = values[k, c]


@ti.kernel
def _scatter(
    column: ti.template(), base: ti.i32, serial: ti.template(), slots: ti.types.ndarray(), values: ti.types.ndarray()
):
    ti.loop_config(serialize=serial)
    for k in range(slots.shape[0]):
        column[base + slots[k]] = values[k]


@ti.kernel
def _gather_vector(column: ti.template(), base: ti.i32, out: ti.types.ndarray()):
    for k in range(out.shape[0]):
        for c in ti.static(range(column.n)):
            out[k, c] = column[base + k][c]


@ti.kernel
def _gather(column: ti.template(), base: ti.i32, out: ti.types.ndarray()):
    for k in range(out.shape[0]):
        out[k] = column[base + k]


@ti.kernel
def _rows_out(
    a: ti.template(),
    base: ti.i32,
    serial: ti.template(),
    slots: ti.types.ndarray(),
    reals: ti.types.ndarray(),
    alive: ti.types.ndarray(),
    ids: ti.types.ndarray(),
):
    """Rows of these slots: reals[k] = pos, vel, mass, inv_mass, age, life, then the optional
    columns (the arena's row layout); alive and id beside."""
    ti.loop_config(serialize=serial)
    for k in range(slots.shape[0]):
        i = base + slots[k]
        for c in ti.static(range(3)):
            reals[k, c] = a.pos[i][c]
            reals[k, 3 + c] = a.vel[i][c]
        reals[k, 6], reals[k, 7], reals[k, 8], reals[k, 9] = a.mass[i], a.inv_mass[i], a.age[i], a.life[i]
        for j in ti.static(range(len(a.extra_fields))):
            if ti.static(a.extra_widths[j] == 1):
                reals[k, a.extra_offsets[j]] = a.extra_fields[j][i]
            else:
                for c in ti.static(range(a.extra_widths[j])):
                    reals[k, a.extra_offsets[j] + c] = a.extra_fields[j][i][c]
        alive[k], ids[k] = a.alive[i], a.id[i]


@ti.kernel
def _rows_in(
    a: ti.template(),
    base: ti.i32,
    serial: ti.template(),
    extra: ti.template(),
    slots: ti.types.ndarray(),
    reals: ti.types.ndarray(),
    alive: ti.types.ndarray(),
    ids: ti.types.ndarray(),
):
    """Write rows (the layout of _rows_out) into these slots: the core columns, and the optional
    ones too when `extra`; the slots' retired marks are cleared."""
    ti.loop_config(serialize=serial)
    for k in range(slots.shape[0]):
        i = base + slots[k]
        for c in ti.static(range(3)):
            a.pos[i][c] = reals[k, c]
            a.vel[i][c] = reals[k, 3 + c]
        a.mass[i], a.inv_mass[i], a.age[i], a.life[i] = reals[k, 6], reals[k, 7], reals[k, 8], reals[k, 9]
        if ti.static(extra):
            for j in ti.static(range(len(a.extra_fields))):
                if ti.static(a.extra_widths[j] == 1):
                    a.extra_fields[j][i] = reals[k, a.extra_offsets[j]]
                else:
                    for c in ti.static(range(a.extra_widths[j])):
                        a.extra_fields[j][i][c] = reals[k, a.extra_offsets[j] + c]
        a.alive[i], a.id[i], a.retired[i] = alive[k], ids[k], ti.u8(0)


@ti.func
def harvest_deaths(a: ti.template(), base, n, number, serial: ti.template(), out: ti.template()):
    """out[0] = how many slots kernels retired since the last harvest, out[1] = the sentinel's
    count, out[2:2 + out[0]] = those slots (the pool's own, in any order); their marks are cleared."""
    out[0] = 0
    out[1] = a.flag_count[number]
    ti.loop_config(serialize=serial)
    for k in range(n):
        if a.retired[base + k] != 0:
            a.retired[base + k] = ti.u8(0)
            out[2 + ti.atomic_add(out[0], 1)] = k


@ti.kernel
def _harvest(a: ti.template(), base: ti.i32, n: ti.i32, number: ti.i32, serial: ti.template(), out: ti.types.ndarray()):
    harvest_deaths(a, base, n, number, serial, out)


@ti.kernel
def _move(
    a: ti.template(),
    base: ti.i32,
    serial: ti.template(),
    slots: ti.types.ndarray(),
    pos: ti.types.ndarray(),
    vel: ti.types.ndarray(),
    set_pos: ti.i32,
    set_vel: ti.i32,
):
    """New positions and/or velocities (the flags say which) for these slots."""
    ti.loop_config(serialize=serial)
    for k in range(slots.shape[0]):
        i = base + slots[k]
        for c in ti.static(range(3)):
            if set_pos:
                a.pos[i][c] = pos[k, c]
            if set_vel:
                a.vel[i][c] = vel[k, c]


@ti.kernel
def _retire(a: ti.template(), base: ti.i32, serial: ti.template(), slots: ti.types.ndarray()):
    ti.loop_config(serialize=serial)
    for k in range(slots.shape[0]):
        a.alive[base + slots[k]] = ti.u8(0)


@ti.kernel
def _take_behind(
    a: ti.template(),
    base: ti.i32,
    n: ti.i32,
    serial: ti.template(),
    plane: ti.types.ndarray(),
    found: ti.types.ndarray(),
    slots: ti.types.ndarray(),
    motion: ti.types.ndarray(),
    ids: ti.types.ndarray(),
):
    """Retire the live particles on or behind the plane (point plane[0:3], normal plane[3:6], in the
    pool's float type: (x - point) . normal <= 0) and list them: found[0] of them, their slots, pos
    and vel (motion[k] = x, v) and ids, in any order."""
    found[0] = 0
    ti.loop_config(serialize=serial)
    for k in range(n):
        i = base + k
        if a.alive[i] & ALIVE:
            x = a.pos[i]
            depth = (x[0] - plane[0]) * plane[3] + (x[1] - plane[1]) * plane[4] + (x[2] - plane[2]) * plane[5]
            if depth <= 0.0:
                a.alive[i] = ti.u8(0)
                j = ti.atomic_add(found[0], 1)
                slots[j], ids[j] = k, a.id[i]
                for c in ti.static(range(3)):
                    motion[j, c] = x[c]
                    motion[j, 3 + c] = a.vel[i][c]


@ti.kernel
def _live_maxima(a: ti.template(), base: ti.i32, n: ti.i32, serial: ti.template(), out: ti.types.ndarray()):
    out[0] = 0.0
    out[1] = 0.0
    ti.loop_config(serialize=serial)
    for i in range(base, base + n):
        if a.alive[i] != 0:
            ti.atomic_max(out[0], ti.cast(a.inv_mass[i], ti.f64))
            ti.atomic_max(out[1], ti.cast(vec3.norm(a.vel[i]), ti.f64))


class Particles:  # not @ti.data_oriented: kernels take its arena, and plain attribute access is fast
    """A fixed-capacity particle pool (state; see the module docstring for the columns).

    In kernels: p.arena's fields at global slots p.base .. p.base + p.capacity - 1."""

    def __init__(self, capacity: int, columns=(), name: str = "particles"):
        runtime = ensure_init()
        if not isinstance(name, str) or not name.isidentifier():
            raise ParameterError(f"name={name!r} is not allowed; use a short identifier such as 'sparks'")
        self.name = name  # how snapshots and comparisons call this pool
        capacity = validate.integer("capacity", capacity, low=1)
        if capacity > MAX_CAPACITY:
            raise ParameterError(f"capacity={capacity} is too large; allowed: 1 to {MAX_CAPACITY}")
        columns = validate.names("columns", columns, tuple(OPTIONAL_COLUMNS))
        memory.reserve(
            capacity * bytes_per_particle(columns, runtime.precision),
            f"a pool of {capacity:,} particles ({name!r})",
            "use a smaller capacity (fewer particles)",
        )
        self.capacity = capacity
        self.serial = capacity < SERIAL_BELOW
        self.columns = columns
        self.real = runtime.real
        self._next_id = 0
        # bumped whenever particles are added, retired, loaded or get new masses (stability is then re-checked)
        self.version = 0
        self.arena, self.base, self.number = arenas.place(columns, capacity, self.real)
        arenas.release_when_unused(self, self.arena, self.base, capacity, self.number)
        a = self.arena
        self.pos, self.vel, self.mass, self.inv_mass = a.pos, a.vel, a.mass, a.inv_mass
        self.age, self.life, self.alive, self.id = a.age, a.life, a.alive, a.id
        self.extra = {name: a.extra[name] for name in columns}
        # the host's books of the slots (alive, id), kept by every write and by harvest() after each step,
        # so counting, finding free slots and listing the live ones copy nothing from the device
        self._alive = np.zeros(capacity, dtype=bool)
        self._ids = np.zeros(capacity, dtype=np.int64)
        self._harvest_out = np.zeros(capacity + 2, dtype=np.int32)
        self._deaths = None  # a list of slot arrays retired since take_deaths(), once someone watches

    # ------------------------------------------------------------------ host <-> fields
    def rate_maxima(self) -> tuple:
        """(largest 1/m in 1/kg, largest |v| in m/s) over the live particles, 0 where none is live:
        the reductions force rates need, on the device (a max does not depend on the order, so it
        is the same at any thread count)."""
        out = np.zeros(2, np.float64)
        _live_maxima(self.arena, self.base, self.capacity, self.serial, out)
        return float(out[0]), float(out[1])

    def core_arrays(self) -> dict:
        """Every core column over all slots (free ones included), as numpy arrays."""
        return self.rows(np.arange(self.capacity, dtype=np.int32), extra=False)

    def rows(self, slots, extra: bool = True) -> dict:
        """The rows of these slots (every core column, and the optional ones with extra), gathered
        on the device in one launch: work in proportion to the slots, not the pool."""
        slots = np.ascontiguousarray(slots, dtype=np.int32)
        n, a = len(slots), self.arena
        reals = np.empty((n, a.row_width), self.numpy_real)
        alive, ids = np.empty(n, np.uint8), np.empty(n, np.int64)
        if n:
            _rows_out(a, self.base, few(slots), slots, reals, alive, ids)
        spans = {"pos": (0, 3), "vel": (3, 3), "mass": (6, 1), "inv_mass": (7, 1), "age": (8, 1), "life": (9, 1)}
        if extra:
            spans.update({name: (a.row_offsets[name], OPTIONAL_COLUMNS[name][0]) for name in self.columns})
        out = {
            name: np.ascontiguousarray(reals[:, offset] if width == 1 else reals[:, offset : offset + width])
            for name, (offset, width) in spans.items()
        }
        out.update(alive=alive, id=ids)
        return out

    def array(self, name: str) -> np.ndarray:
        """One column over all slots, (capacity,) or (capacity, k), as a numpy array."""
        field = self.column(name)
        width = getattr(field, "n", None)
        dtype = {"alive": np.uint8, "id": np.int64}.get(name, self.numpy_real)
        out = np.empty((self.capacity,) if width is None else (self.capacity, width), dtype)
        (_gather if width is None else _gather_vector)(field, self.base, out)
        return out

    def write(self, slots: np.ndarray, values: dict) -> None:
        """Write per-slot values into columns: all core columns together, optional ones by name
        (all of them in the same launch when all are given).
        A raw write: it does not bump version (add, update, retire and load do)."""
        slots = np.ascontiguousarray(slots, dtype=np.int32)
        a, n = self.arena, len(slots)
        given = [name for name in self.columns if name in values]
        extra = len(given) == len(self.columns)
        reals = np.empty((n, a.row_width if extra else CORE_REALS), self.numpy_real)
        reals[:, 0:3], reals[:, 3:6] = values["pos"], values["vel"]
        for k, name in enumerate(("mass", "inv_mass", "age", "life")):
            reals[:, 6 + k] = values[name]
        if extra:
            for name in given:
                offset, width = a.row_offsets[name], OPTIONAL_COLUMNS[name][0]
                reals[:, offset : offset + width] = np.reshape(values[name], (n, width))
        alive = np.ascontiguousarray(values["alive"], dtype=np.uint8)
        ids = np.ascontiguousarray(values["id"], dtype=np.int64)
        if n:
            _rows_in(a, self.base, few(slots), extra, slots, reals, alive, ids)
        if not extra and given:
            self.set_columns(slots, **{name: values[name] for name in given})
        self._alive[slots], self._ids[slots] = (alive & ALIVE).astype(bool), ids

    # ------------------------------------------------------------------ host-side API
    def add(
        self, pos, vel=(0.0, 0.0, 0.0), mass=1.0, life=float("inf"), pinned=False, age=0.0, **columns
    ) -> np.ndarray:
        """Add particles into the lowest free slots and return their ids (int64, ascending).

        pos: (n, 3) m; vel: (3,) or (n, 3) m/s; mass: scalar or (n,) kg > 0; life: scalar or (n,)
        s > 0 (inf = immortal); pinned: bool or (n,); age: scalar or (n,) s, the time since birth (an
        emitter born between substeps passes its offset; negative = born later in the coming step);
        optional columns by name, scalar/row or (n, k).
        Raises CapacityError when fewer than n slots are free (nothing is added then).
        """
        shape = np.shape(pos) if _is_numeric(pos) else None
        if shape is None or len(shape) != 2 or shape[1] != 3 or shape[0] < 1:
            raise ParameterError(f"pos has shape {shape}; allowed: an array of shape (n, 3) with n >= 1")
        n = shape[0]
        pos_arr = validate.per_item("pos", pos, n, width=3)
        vel_arr = validate.per_item("vel", vel, n, width=3)
        mass_arr = validate.per_item("mass", mass, n, low=1.0 / validate.LIMIT)
        life_arr = validate.per_item("life", life, n, low=0.0, low_open=True, allow_inf=True)
        pinned_arr = validate.flags("pinned", pinned, n)
        age_arr = validate.per_item("age", age, n)
        unknown = set(columns) - set(self.columns)
        if unknown:
            name = sorted(unknown)[0]
            have = ", ".join(self.columns) or "none"
            raise ParameterError(
                f"column {name!r} was not allocated; this pool has: {have} (pass columns=... to Particles)"
            )
        extra = {name: _column_values(name, columns.get(name, OPTIONAL_COLUMNS[name][1]), n) for name in self.columns}

        free = np.flatnonzero(~self._alive)
        if free.size < n:
            raise CapacityError(f"cannot add {n} particles: {free.size} of capacity {self.capacity} slots are free")
        slots = free[:n].astype(np.int32)
        ids = np.arange(self._next_id, self._next_id + n, dtype=np.int64)
        self._next_id += n
        self.version += 1

        inv_mass = np.where(pinned_arr, 0.0, 1.0 / mass_arr)
        self.write(
            slots,
            dict(
                pos=pos_arr,
                vel=vel_arr,
                mass=mass_arr,
                inv_mass=inv_mass,
                age=age_arr,
                life=life_arr,
                id=ids,
                alive=np.ones(n, dtype=np.uint8),
                **extra,
            ),
        )
        return ids

    @property
    def numpy_real(self):
        """The NumPy float type of the pool's float columns (np.float32 or np.float64)."""
        return np.float64 if self.real == ti.f64 else np.float32

    def set_columns(self, slots, **columns) -> None:
        """Write optional columns of these slots as given, e.g. set_columns(s, orientation=q)."""
        unknown = sorted(set(columns) - set(self.columns))
        if unknown:
            raise ParameterError(
                f"column {unknown[0]!r} was not allocated; this pool has: {', '.join(self.columns) or 'none'}"
            )
        slots = np.ascontiguousarray(slots, dtype=np.int32)
        for name, values in columns.items():
            value = np.ascontiguousarray(values, dtype=self.numpy_real)
            (_scatter_vector if value.ndim == 2 else _scatter)(self.extra[name], self.base, few(slots), slots, value)

    @property
    def all_columns(self) -> tuple:
        """Names of every allocated column, core first."""
        return CORE_COLUMNS + self.columns

    def column(self, name: str):
        """The Taichi field holding a column, core or optional."""
        if name in CORE_COLUMNS:
            return getattr(self, name)
        if name in self.extra:
            return self.extra[name]
        raise ParameterError(f"no column {name!r}; this pool has: {', '.join(CORE_COLUMNS + self.columns)}")

    def live_slots(self, core: dict | None = None) -> np.ndarray:
        """Slots of the live particles, ordered by particle id (core: core_arrays(), if at hand)."""
        alive, ids = (self._alive, self._ids) if core is None else (core["alive"], core["id"])
        slots = np.flatnonzero(alive)
        return slots[np.argsort(ids[slots], kind="stable")]

    def slots_of(self, ids, name: str = "ids") -> np.ndarray:
        """Slots (int32) of the live particles with these ids; ParameterError for any that is not live."""
        ids = np.asarray(ids)
        if ids.size and not np.issubdtype(ids.dtype, np.integer):
            raise ParameterError(f"{name} must be integer particle ids; got dtype {ids.dtype}")
        live = self.live_slots()
        live_ids = self._ids[live]
        where = np.minimum(np.searchsorted(live_ids, ids), max(live_ids.size - 1, 0))
        known = (live_ids[where] == ids) if live_ids.size else np.zeros(ids.shape, dtype=bool)
        if not np.all(known):
            missing = int(ids[~known].flat[0])
            raise ParameterError(
                f"{name} contains particle id {missing}, which is not a live particle (live ids: {_id_range(live_ids)})"
            )
        return live[where].astype(np.int32)

    def update(self, slots, **changes) -> None:
        """Change some core columns of these slots, keeping the others (e.g. update(s, vel=v)).
        Changing mass, inv_mass, alive or id bumps version, so simulations re-check their stability."""
        slots = np.ascontiguousarray(slots, dtype=np.int32)
        if slots.size and set(changes) <= {"pos", "vel"}:  # moving particles (driven roots): one launch
            shape = (len(slots), 3)
            pos, vel = (
                np.ascontiguousarray(np.broadcast_to(changes.get(k, 0.0), shape), self.numpy_real)
                for k in ("pos", "vel")
            )
            _move(self.arena, self.base, few(slots), slots, pos, vel, "pos" in changes, "vel" in changes)
        elif slots.size:
            core = self.rows(slots, extra=False)  # these slots' rows only
            values = {name: core[name] for name in CORE_COLUMNS}
            values.update(changes)
            self.write(slots, values)
            if RATE_COLUMNS.intersection(changes):
                self.version += 1

    def retire(self, ids) -> None:
        """Retire the live particles with these ids now (their slots become free)."""
        ids = np.asarray(ids, dtype=np.int64)
        if ids.size:
            slots = self.slots_of(ids)
            _retire(self.arena, self.base, few(slots), slots)
            self._book_retired(slots)
            self.version += 1

    def harvest(self) -> int:
        """After kernels stepped the pool: take the slots they retired into the host's books (work
        in proportion to them); returns the sentinel's count of flagged events. A simulation calls
        it after every step. Deaths do not bump version (the stability re-check is for additions,
        retire() and new masses), as before the books were kept."""
        _harvest(self.arena, self.base, self.capacity, self.number, self.serial, self._harvest_out)
        return self.take_harvest()

    @property
    def harvest_buffer(self) -> np.ndarray:
        """Where a kernel that harvests as its last work writes (see harvest(); then take_harvest())."""
        return self._harvest_out

    def take_harvest(self) -> int:
        """Book what the last harvest wrote into harvest_buffer; returns the sentinel's count."""
        out = self._harvest_out
        count = int(out[0])
        self._book_retired(out[2 : 2 + count].copy())
        return int(out[1])

    def _book_retired(self, slots: np.ndarray) -> None:
        """Retired slots into the books (and the deaths' watch, once someone watches)."""
        self._alive[slots] = False
        if self._deaths is not None and len(slots):
            self._deaths.append(slots)

    def take_deaths(self) -> np.ndarray:
        """The slots retired (by kernels or retire()) since the last call, ascending (kernels' threads
        find them in any order); the first
        call starts the watch (fx.triggers.DeathWatch). Their rows keep their last values until
        the slots are reused."""
        taken = self._deaths or []
        self._deaths = []
        return np.sort(np.concatenate(taken)).astype(np.int32) if taken else np.zeros(0, dtype=np.int32)

    def take_behind(self, point, normal) -> dict:
        """Retire the live particles on or behind the plane through `point` with unit `normal`
        ((x - point) . normal <= 0 in the pool's float type) in one launch, and return them ordered
        by id: id, pos and vel as they were."""
        plane = np.array([*point, *normal], dtype=self.numpy_real)
        found, slots = np.zeros(1, np.int32), np.empty(self.capacity, np.int32)
        motion, ids = np.empty((self.capacity, 6), self.numpy_real), np.empty(self.capacity, np.int64)
        _take_behind(self.arena, self.base, self.capacity, self.serial, plane, found, slots, motion, ids)
        count = int(found[0])
        order = np.argsort(ids[:count], kind="stable")
        slots, motion = slots[:count][order], motion[:count][order]
        if count:
            self._book_retired(slots)
            self.version += 1
        return {"id": ids[:count][order], "pos": motion[:, :3].copy(), "vel": motion[:, 3:].copy()}

    @property
    def next_id(self) -> int:
        """The id the next added particle gets (ids are never reused)."""
        return self._next_id

    def load(self, columns: dict, next_id: int, checked: bool = False) -> None:
        """Overwrite every slot with `columns` (name -> (capacity, ...) array: every core column and
        the optional ones) and set the next id: the pool as a snapshot recorded it. Bumps version,
        and (unless checked: columns this process's steps have checked) sets flag_count so the next
        step's sentinel looks at the loaded alive bytes' flags."""
        next_id = validate.integer("next_id", next_id, low=0)
        self.write(np.arange(self.capacity), columns)
        self._next_id = next_id
        if self._deaths is not None:
            self._deaths = []
        self.version += 1
        if not checked:
            self.arena.flag_count[self.number] = 1

    def free_slots(self) -> int:
        """How many more particles fit."""
        return self.capacity - self.count

    @property
    def flag_count(self) -> int:
        """The non-finite events the kernels flagged since a sentinel last read them."""
        return int(self.arena.flag_count[self.number])

    @property
    def count(self) -> int:
        """Number of live particles."""
        return int(np.count_nonzero(self._alive))

    def state(self) -> dict:
        """The live particles as numpy arrays, ordered by id.

        Keys: id (n,), pos (n, 3), vel (n, 3), mass (n,), pinned (n,) bool, age (n,), life (n,),
        then each optional column.
        """
        slots = self.live_slots()
        rows = self.rows(slots)
        out = {name: rows[name] for name in ("id", "pos", "vel", "mass")}
        out["pinned"] = rows["inv_mass"] == 0
        out["age"], out["life"] = rows["age"], rows["life"]
        for name in self.columns:
            out[name] = rows[name]
        return out


def _column_values(name: str, value, n: int) -> np.ndarray:
    """Checked values of an optional column for n particles."""
    width = OPTIONAL_COLUMNS[name][0]
    low = 0.0 if name in ("color", "size") else None
    values = validate.per_item(name, value, n, width=None if width == 1 else width, low=low)
    if name == "orientation":
        norm = np.linalg.norm(values, axis=1)
        if np.any(norm < 1e-6):
            k = int(np.flatnonzero(norm < 1e-6)[0])
            raise ParameterError(
                f"orientation[{k}]={values[k].tolist()} is not a rotation; use a non-zero quaternion (w, x, y, z)"
            )
        values = values / norm[:, None]
    return values


def _is_numeric(value) -> bool:
    try:
        np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        return False
    return True


def _id_range(ids: np.ndarray) -> str:
    if ids.size == 0:
        return "none"
    return f"{int(ids.min())}..{int(ids.max())}" if ids.size > 1 else str(int(ids[0]))
