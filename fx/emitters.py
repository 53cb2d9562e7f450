"""Emitters: where, when and how particles are born, and how they look over their lives.

Parameters only, plus each emitter's counters (spawned, carried fraction, dropped). Emission is
decided on the host and is deterministic: the number per frame comes from the rate with its
fractional remainder carried over (so it does not depend on the frame rate) plus bursts, and
every random draw is fx.rng of (the emitter's own seed, its spawn index, a stream), so adding an
emitter to a scene never reshuffles another's particles.

Sub-frame birth: each particle has its own birth time within the frame (the rate stream's are
evenly spaced, a burst's are its time). Emitters run after the frame is stepped and place each
particle where its initial velocity has carried it since birth, age = time since birth, so a
frame never shows a sheet of particles born together, and a scene moves the same at any frame rate.

Capacity policy: when a pool is full, new particles are dropped (live ones are never
overwritten); the emitter counts them in `dropped`, and the scene reports the total once.

Shapes (positions, m): point, ball (uniform in volume: r = R u^(1/3)), sphere (shell), disk
(uniform in area: r = R sqrt(u)), box, line, cone (uniform in the volume of a cone with its apex
at the centre, opening along `axis` with half-angle size[0] degrees, `radius` long: depth
R u^(1/3), then uniform over that depth's disk). Directions: uniform in a cone of half-angle `spread`
about `direction` (uniform on the spherical cap: cos theta uniform in [cos spread, 1]); a spread
of 180 degrees is the whole sphere.
"""

import dataclasses
import math

import numpy as np
import taichi as ti

from fx import validate
from fx.errors import ParameterError
from fx.rng import hash_u32_np, uniform, uniform_np

SHAPES = ("point", "ball", "sphere", "disk", "box", "line", "cone")


def _basis(axis):
    """Two unit vectors perpendicular to axis (and to each other)."""
    axis = np.asarray(axis, dtype=float)
    helper = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(axis, helper)
    u /= np.linalg.norm(u)
    return u, np.cross(axis, u)


def sample_shape(shape, center, radius, size, axis, seed, index, stream=0):
    """(n, 3) positions for spawn indices `index` (see the module docstring)."""
    index = np.asarray(index, dtype=np.int64)
    u = [uniform_np(seed, index, stream + k) for k in range(3)]
    center = np.asarray(center, dtype=float)
    if shape == "point":
        offset = np.zeros((index.size, 3))
    elif shape in ("ball", "sphere"):
        direction = cone_directions((0, 0, 1), 180.0, seed, index, stream + 3)
        r = radius * (np.cbrt(u[0]) if shape == "ball" else 1.0)
        offset = direction * np.reshape(r, (-1, 1))
    elif shape == "disk":
        a, b = _basis(axis)
        r, phi = radius * np.sqrt(u[0]), 2 * math.pi * u[1]
        offset = (r * np.cos(phi))[:, None] * a + (r * np.sin(phi))[:, None] * b
    elif shape == "cone":
        a, b = _basis(axis)
        depth = radius * np.cbrt(u[0])
        r = depth * math.tan(math.radians(size[0])) * np.sqrt(u[1])
        phi = 2 * math.pi * u[2]
        axis_unit = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
        offset = depth[:, None] * axis_unit + (r * np.cos(phi))[:, None] * a + (r * np.sin(phi))[:, None] * b
    elif shape == "box":
        offset = (np.stack(u, axis=1) - 0.5) * np.asarray(size, dtype=float)
    else:  # line from center - size/2 to center + size/2
        offset = (u[0] - 0.5)[:, None] * np.asarray(size, dtype=float)
    return center + offset


def cone_directions(axis, spread_deg, seed, index, stream=0):
    """(n, 3) unit directions uniform on the cap of half-angle spread_deg about axis."""
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    cos_max = math.cos(math.radians(spread_deg))
    z = 1.0 - uniform_np(seed, index, stream) * (1.0 - cos_max)
    phi = 2 * math.pi * uniform_np(seed, index, stream + 1)
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    a, b = _basis(axis)
    return (r * np.cos(phi))[:, None] * a + (r * np.sin(phi))[:, None] * b + z[:, None] * axis


@dataclasses.dataclass(frozen=True)
class Flight:
    """How a particle moves between its birth and the moment it is spawned (parameters): under
    constant gravity g (m/s^2) and linear drag towards the air velocity w (m/s) at `rate` k (1/s),

        a = g + k (w - v),   v_inf = w + g / k,
        v(t) = v_inf + (v0 - v_inf) e^(-k t),   x(t) = x0 + v_inf t + (v0 - v_inf)(1 - e^(-k t)) / k

    exactly (k = 0: v = v0 + g t, x = x0 + v0 t + g t^2 / 2). Give an emitter the flight of the
    forces its pool feels and sub-frame birth is exact for them; other forces are then left out
    for at most one frame."""

    gravity: tuple = (0.0, 0.0, 0.0)
    rate: float = 0.0
    air: tuple = (0.0, 0.0, 0.0)

    def fly(self, pos: np.ndarray, vel: np.ndarray, t: np.ndarray):
        """(positions, velocities) after flying t s (t: (n,), pos and vel: (n, 3))."""
        g = np.asarray(self.gravity, dtype=float)
        t = np.asarray(t, dtype=float)[:, None]
        if self.rate == 0.0:
            return pos + vel * t + 0.5 * g * t * t, vel + g * t
        k = float(self.rate)
        v_inf = np.asarray(self.air, dtype=float) + g / k
        decay = -np.expm1(-k * t)  # 1 - e^(-k t), accurate for small k t
        return pos + v_inf * t + (vel - v_inf) * decay / k, vel - (vel - v_inf) * decay


@dataclasses.dataclass(frozen=True)
class Burst:
    """`count` particles at `time` s, repeated `cycles` times every `interval` s, each cycle firing
    with `probability` (drawn from the emitter's random stream, so the same seed fires the same)."""

    time: float = 0.0
    count: int = 10
    cycles: int = 1
    interval: float = 1.0
    probability: float = 1.0


class DeathWatch:
    """Finds the particles of a pool that died during a frame (for sub-emitters on death).

    before() records which slots hold live particles; deaths() returns, for those that retired
    since, in the order they died, their rows as they died (every column; a retired slot keeps its last values until it
    is reused: call deaths() before anything is added to the pool) and "since": how long ago each died,
    age - life in s, so a sub-emitter can place its burst where and when the death happened.
    Meant for small pools (rockets, stars): it copies the pool to the host.
    """

    def __init__(self, pool):
        self.pool = pool
        self._slots = self._ids = None

    def before(self) -> None:
        alive, ids = self.pool.index_arrays()
        self._slots = np.flatnonzero(alive & 1)
        self._ids = ids[self._slots]

    def deaths(self) -> dict:
        columns = self.pool.core_arrays()
        dead = self._slots[(columns["alive"][self._slots] & 1 == 0) & (columns["id"][self._slots] == self._ids)]
        since = np.maximum(columns["age"][dead] - columns["life"][dead], 0.0).astype(float)
        # in the order they died (then by id): the same at any frame rate, so their sub-emitters' ids are too
        order = np.lexsort((columns["id"][dead], -since))
        dead = dead[order]
        rows = {name: columns[name][dead] for name in ("id", "pos", "vel", "mass", "age", "life")}
        rows.update({name: self.pool.extra[name].to_numpy()[dead] for name in self.pool.columns})
        rows["since"] = since[order]
        return rows


class Emitter:
    """One source of particles into one pool (parameters + counters).

    rate: particles/s; bursts: Burst list; shape/center/radius/size/axis: where; direction and
    spread (degrees), speed (lo, hi) m/s: initial velocity; life (lo, hi) s; tints: colours to pick
    from (tint column); sizes (lo, hi) m (size column); mass kg; key: an integer naming the emitter
    within its scene, which makes its random streams its own; flight: how particles move from
    their birth to their spawning (a Flight; straight lines by default).
    """

    def __init__(self, pool, key: int, seed: int = 0, rate: float = 0.0, bursts=(), shape="point",
                 center=(0.0, 0.0, 0.0), radius=0.0, size=(0.0, 0.0, 0.0), axis=(0.0, 1.0, 0.0),
                 direction=(0.0, 1.0, 0.0), spread=0.0, speed=(0.0, 0.0), life=(1.0, 1.0), tints=((1.0, 1.0, 1.0),),
                 sizes=(0.01, 0.01), mass=1.0, flight=Flight()):
        self.pool = pool
        self.seed = int(hash_u32_np(validate.seed("seed", seed), validate.integer("key", key, low=0), 7))
        self.rate = validate.scalar("rate", rate, low=0.0)
        self.bursts = tuple(bursts)
        self.shape = validate.choice("shape", shape, SHAPES)
        self.center, self.radius, self.size, self.axis = center, radius, size, axis
        self.direction, self.spread = validate.unit_vector3("direction", direction), validate.scalar("spread", spread, low=0.0, high=180.0)
        self.speed, self.life, self.sizes = tuple(speed), tuple(life), tuple(sizes)
        if self.life[0] <= 0 or self.life[1] < self.life[0]:
            raise ParameterError(f"life={self.life} is not allowed; use (lo, hi) with 0 < lo <= hi")
        self.tints = np.asarray(tints, dtype=float).reshape(-1, 3)
        self.mass = mass
        if not isinstance(flight, Flight):
            raise ParameterError(f"flight={flight!r} is not allowed; use fx.emitters.Flight(gravity, rate, air)")
        self.flight = flight
        self.spawned = 0
        self.dropped = 0
        self._carry = 0.0

    def counters(self) -> dict:
        """The emitter's state, for snapshots: particles spawned and dropped, the carried fraction."""
        return {"spawned": self.spawned, "dropped": self.dropped, "carry": self._carry}

    def set_counters(self, counters: dict) -> None:
        self.spawned, self.dropped = int(counters["spawned"]), int(counters["dropped"])
        self._carry = float(counters["carry"])

    def count_in(self, t0: float, dt: float) -> int:
        """How many to spawn for the frame [t0, t0 + dt): rate with carry-over, plus bursts."""
        return len(self.birth_times(t0, dt))

    def birth_times(self, t0: float, dt: float) -> np.ndarray:
        """The birth time of each particle due in [t0, t0 + dt), in s, in spawn order: the rate
        stream's j-th is born when the carried count reaches j (t0 + (j - carry) / rate), then
        the bursts at their times. Advances the carry."""
        carry = self._carry
        self._carry += self.rate * dt
        n = int(math.floor(self._carry + 1e-9))
        self._carry -= n
        times = [t0 + np.minimum((np.arange(1, n + 1) - carry) / self.rate, dt)] if n else []
        for k, burst in enumerate(self.bursts):
            for cycle in range(burst.cycles):
                t = burst.time + cycle * burst.interval
                if t0 - 1e-9 <= t < t0 + dt - 1e-9:
                    fire = burst.probability >= 1.0 or uniform_np(self.seed, k * 1000 + cycle, 99) < burst.probability
                    if fire:
                        times.append(np.full(burst.count, max(t, t0)))
        return np.concatenate(times) if times else np.zeros(0)

    def emit(self, t0: float, dt: float, origin=None, velocity=None, tint=None) -> np.ndarray:
        """Spawn the particles born during the frame [t0, t0 + dt) as they are at its end: call it
        after stepping that frame. Each has flown from its own birth time (see spawn's `since`),
        so emission looks and moves the same at any frame rate, with no bands or beads of
        particles born together; returns their ids."""
        births = self.birth_times(t0, dt)
        return self.spawn(len(births), origin, velocity, tint, since=t0 + dt - births)

    def spawn(self, n: int, origin=None, velocity=None, tint=None, since=0.0) -> np.ndarray:
        """Add n particles (at `origin` instead of the shape's centre, plus `velocity` inherited, with
        `tint` instead of a random pick); returns their ids. Beyond capacity they are dropped and counted.

        since: s >= 0, scalar or (n,), how long ago each particle was born: it starts where the
        emitter's Flight has carried it since, with age = since. The flight knows gravity and
        linear drag only, not colliders or other forces (keep since within a frame)."""
        since = np.broadcast_to(np.asarray(since, dtype=float), (max(n, 0),))
        room = self.pool.free_slots()
        if n > room:  # the last ones are dropped, with their per-particle origins, velocities, tints
            self.dropped += n - room
            origin, velocity, tint = (_first_rows(value, n, room) for value in (origin, velocity, tint))
            n = room
            since = since[:n]
        if n <= 0:
            return np.zeros(0, dtype=np.int64)
        index = self.spawned + np.arange(n)
        self.spawned += n
        s = self.seed
        pos = sample_shape(self.shape, self.center if origin is None else origin, self.radius, self.size,
                           self.axis, s, index, stream=10)
        speed = self.speed[0] + (self.speed[1] - self.speed[0]) * uniform_np(s, index, 20)
        vel = cone_directions(self.direction, self.spread, s, index, stream=21) * speed[:, None]
        if velocity is not None:
            vel = vel + np.asarray(velocity, dtype=float)
        pos, vel = self.flight.fly(pos, vel, since)
        life = self.life[0] + (self.life[1] - self.life[0]) * uniform_np(s, index, 30)
        columns = {}
        if "tint" in self.pool.columns:
            pick = (uniform_np(s, index, 40) * len(self.tints)).astype(int) % len(self.tints)
            columns["tint"] = self.tints[pick] if tint is None else np.broadcast_to(tint, (n, 3))
            if "color" in self.pool.columns:
                columns["color"] = columns["tint"]
        if "size" in self.pool.columns:
            columns["size"] = self.sizes[0] + (self.sizes[1] - self.sizes[0]) * uniform_np(s, index, 50)
            if "birth_size" in self.pool.columns:
                columns["birth_size"] = columns["size"]
        return self.pool.add(pos=pos, vel=vel, mass=self.mass, life=life, age=since, **columns)


def _first_rows(value, n: int, keep: int):
    """value[:keep] if it has one row per particle (n rows), else value (shared by all)."""
    if value is None:
        return None
    array = np.asarray(value, dtype=float)
    return array[:keep] if array.ndim == 2 and len(array) == n else value


@ti.data_oriented
class LifeLook:
    """Colour over life: color = tint * colour(u) * brightness(u) * (1 - flicker * noise), per
    frame, with u = age / life in [0, 1].

    brightness: piecewise-linear keys ((u, value), ...); colour: piecewise-linear RGB keys
    ((u, (r, g, b)), ...), white if not given; flicker: the depth of a per-particle, per-frame hash
    noise in [0, 1) (sparks twinkle; the same on every run); size: piecewise-linear keys
    ((u, factor), ...) for size = birth_size * factor (needs the size and birth_size columns).
    """

    def __init__(self, pool, brightness=((0.0, 1.0), (1.0, 0.0)), flicker=0.0, seed=0, colour=None, size=None):
        self.pool = pool
        if size is not None and not {"size", "birth_size"} <= set(pool.columns):
            raise ParameterError("size over life needs the pool's size and birth_size columns")
        self.size_keys = tuple((float(u), float(v)) for u, v in sorted(size or ()))
        self.keys = tuple((float(u), float(v)) for u, v in sorted(brightness))
        self.colour_keys = tuple((float(u), tuple(float(c) for c in rgb)) for u, rgb in sorted(colour or ()))
        self.flicker = float(flicker)
        self.seed = validate.seed("seed", seed) & 0x7FFFFFFF  # a kernel literal must fit an i32

    @ti.func
    def ramp(self, keys: ti.template(), u):
        """A piecewise-linear ramp of scalar keys ((u, value), ...) at u, held beyond its ends."""
        value = keys[0][1]
        for k in ti.static(range(len(keys) - 1)):
            u0, v0 = keys[k]
            u1, v1 = keys[k + 1]
            if u >= u0:
                value = v0 + (v1 - v0) * ti.min((u - u0) / ti.max(u1 - u0, 1e-9), 1.0)
        return value

    @ti.func
    def colour(self, u):
        value = ti.Vector([1.0, 1.0, 1.0])
        if ti.static(len(self.colour_keys) > 0):
            value = ti.Vector(self.colour_keys[0][1])
            for k in ti.static(range(len(self.colour_keys) - 1)):
                u0, c0 = self.colour_keys[k]
                u1, c1 = self.colour_keys[k + 1]
                if u >= u0:
                    w = ti.min((u - u0) / ti.max(u1 - u0, 1e-9), 1.0)
                    value = ti.Vector(c0) * (1.0 - w) + ti.Vector(c1) * w
        return value

    @ti.kernel
    def _apply(self, frame: ti.i32):
        p = self.pool
        ti.loop_config(serialize=p.serial)
        for i in range(p.capacity):
            if p.alive[i]:
                u = ti.min(p.age[i] / p.life[i], 1.0)
                b = self.ramp(self.keys, u)
                if ti.static(self.flicker > 0.0):
                    from_hash = _frame_noise(self.seed, p.id[i], frame)
                    b *= 1.0 - self.flicker * from_hash
                p.color[i] = p.tint[i] * self.colour(u) * b
                if ti.static(len(self.size_keys) > 0):
                    p.size[i] = p.birth_size[i] * self.ramp(self.size_keys, u)

    def apply(self, frame: int) -> None:
        self._apply(frame)


@ti.func
def _frame_noise(seed, particle_id, frame):
    return uniform(ti.cast(seed, ti.u32) ^ (ti.cast(frame, ti.u32) * ti.u32(2654435761)), particle_id, 3)
