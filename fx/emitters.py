"""Emitters: where, when and how particles are born (parameters, plus each emitter's counters).

An Emitter spawns into one pool. What it draws from is grouped:

    where     Shape:    point, ball, sphere, disk, box, line or cone, in m
    how fast  Velocity: a cone of directions (spread in degrees about a direction), a speed range
                        in m/s and a base velocity added to every particle
    what      Birth:    life range in s, mass in kg, tints, radius range in m, tumble in rad/s
    each own  traits:   per-particle values from one draw each (fx.emitters.Traits: own speed,
                        own drag coupling, size, brightness), e.g. drops of many sizes
    when      rate (particles per second, the fraction carried from frame to frame, so the count
              does not depend on the frame rate) and Bursts; or triggers: particles born where
              others die, collide or fly (fx.triggers), declared on the emitter.

Emission is decided on the host and is deterministic: every random draw is fx.rng of (the
emitter's own seed, its spawn index, a stream), so adding an emitter to a scene never reshuffles
another's particles.

Sub-frame birth: each particle has its own birth time within the frame (a rate stream's are
evenly spaced, a burst's are its time). Emitters run after the frame is stepped and place each
particle where its Flight has carried it since birth, with age = the time since, so a frame never
shows a sheet of particles born together, and a scene moves the same at any frame rate.

Capacity policy: when a pool is full, new particles are dropped (live ones are never
overwritten); the emitter counts them in `dropped`, and the scene reports the total once.

Distributions: ball uniform in volume (r = R u^(1/3)), sphere on the shell, disk uniform in area
(r = R sqrt(u)), box uniform, line uniform from center - extent/2 to center + extent/2, cone
uniform in the volume of a cone with its apex at the centre, opening along `axis` with half-angle
`angle` degrees, `radius` long (depth R u^(1/3), then uniform over that depth's disk). Directions
are uniform on the spherical cap of half-angle `spread` about `direction` (cos theta uniform in
[cos spread, 1]); a spread of 180 degrees is the whole sphere.
"""

import dataclasses
import functools
import math

import numpy as np

from fx import quat, validate
from fx.errors import ParameterError
from fx.rng import Draws, hash_u32_np, uniform_np

SHAPES = ("point", "ball", "sphere", "disk", "box", "line", "cone")
_BURST_STREAM = 1000  # burst k draws whether a cycle fires from stream 1000 + k, indexed by cycle
# what a spawn draws from, per spawn index: position 10-14, velocity 20-22, life 30, tint 40, size 50
SPAWN_STREAMS = (10, 11, 12, 13, 14, 20, 21, 22, 30, 40, 50)
TRAIT_STREAM = 60  # an emitter's traits draw from this one (only when it has traits)


def _basis(axis):
    """Two unit vectors perpendicular to a unit axis (and to each other)."""
    return _basis_of(tuple(float(c) for c in np.asarray(axis, dtype=float)))


@functools.lru_cache(maxsize=256)
def _basis_of(axis: tuple):
    axis = np.asarray(axis, dtype=float)
    helper = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = np.cross(axis, helper)
    u /= np.linalg.norm(u)
    return u, np.cross(axis, u)


def _pair(name: str, value, low: float = 0.0, low_open: bool = False, allow_inf: bool = False) -> tuple[float, float]:
    """A (lo, hi) range with low <= lo <= hi."""
    try:
        lo, hi = value
    except (TypeError, ValueError):
        raise ParameterError(f"{name}={value!r} is not allowed; use (lo, hi)") from None
    lo = validate.scalar(f"{name}[0]", lo, low=low, low_open=low_open, allow_inf=allow_inf)
    hi = validate.scalar(f"{name}[1]", hi, low=low, low_open=low_open, allow_inf=allow_inf)
    if hi < lo:
        raise ParameterError(f"{name}={(lo, hi)} is not allowed; use (lo, hi) with lo <= hi")
    return lo, hi


@dataclasses.dataclass(frozen=True)
class Shape:
    """Where particles are born (parameters; see the module docstring for the distributions).

    kind: one of SHAPES. center: (3,) m. radius: m (ball, sphere, disk; the cone's length).
    extent: (3,) m, the box's edge lengths or the line's span. axis: the disk's normal or the
    cone's opening direction (normalised). angle: degrees, the cone's half-angle.
    Shape.ball(center, radius), Shape.box(center, extent), ... build one of each kind.
    """

    kind: str = "point"
    center: tuple = (0.0, 0.0, 0.0)
    radius: float = 0.0
    extent: tuple = (0.0, 0.0, 0.0)
    axis: tuple = (0.0, 1.0, 0.0)
    angle: float = 0.0

    def __post_init__(self):
        validate.choice("shape kind", self.kind, SHAPES)
        object.__setattr__(self, "center", validate.vector3("center", self.center))
        object.__setattr__(self, "radius", validate.scalar("radius", self.radius, low=0.0))
        extent = validate.vector3("extent", self.extent)
        if min(extent) < 0:
            raise ParameterError(f"extent={extent} is not allowed; use three lengths >= 0 (m)")
        object.__setattr__(self, "extent", extent)
        object.__setattr__(self, "axis", validate.unit_vector3("axis", self.axis))
        object.__setattr__(self, "angle", validate.scalar("angle", self.angle, low=0.0, high=89.0))

    @classmethod
    def point(cls, center=(0.0, 0.0, 0.0)):
        return cls("point", center)

    @classmethod
    def ball(cls, center, radius):
        return cls("ball", center, radius)

    @classmethod
    def sphere(cls, center, radius):
        return cls("sphere", center, radius)

    @classmethod
    def disk(cls, center, radius, axis=(0.0, 1.0, 0.0)):
        return cls("disk", center, radius, axis=axis)

    @classmethod
    def box(cls, center, extent):
        return cls("box", center, extent=extent)

    @classmethod
    def line(cls, center, extent):
        return cls("line", center, extent=extent)

    @classmethod
    def cone(cls, center, axis, angle, length):
        return cls("cone", center, length, axis=axis, angle=angle)

    def sample(self, seed, index, stream=0, center=None, draws=None) -> np.ndarray:
        """(n, 3) positions for spawn indices `index` (center: (3,) or (n, 3) instead of the shape's;
        draws: an fx.rng.Draws of (seed, index), if at hand)."""
        return sample_shape(self, seed, index, stream, self.center if center is None else center, draws)


def sample_shape(shape: Shape, seed, index, stream, center, draws=None) -> np.ndarray:
    """(n, 3) positions of `shape` about `center` for spawn indices `index`."""
    index = np.asarray(index, dtype=np.int64)
    draws = draws or Draws(seed, index)
    u = [draws(stream + k) for k in range(3)]
    center = np.asarray(center, dtype=float)
    kind, radius = shape.kind, shape.radius
    if kind == "point":
        offset = np.zeros((index.size, 3))
    elif kind in ("ball", "sphere"):
        direction = cone_directions((0, 0, 1), 180.0, seed, index, stream + 3, draws)
        r = radius * (np.cbrt(u[0]) if kind == "ball" else 1.0)
        offset = direction * np.reshape(r, (-1, 1))
    elif kind == "disk":
        a, b = _basis(shape.axis)
        r, phi = radius * np.sqrt(u[0]), 2 * math.pi * u[1]
        offset = (r * np.cos(phi))[:, None] * a + (r * np.sin(phi))[:, None] * b
    elif kind == "cone":
        a, b = _basis(shape.axis)
        depth = radius * np.cbrt(u[0])
        r = depth * math.tan(math.radians(shape.angle)) * np.sqrt(u[1])
        phi = 2 * math.pi * u[2]
        offset = (
            depth[:, None] * np.asarray(shape.axis) + (r * np.cos(phi))[:, None] * a + (r * np.sin(phi))[:, None] * b
        )
    elif kind == "box":
        offset = (np.stack(u, axis=1) - 0.5) * np.asarray(shape.extent, dtype=float)
    else:  # line from center - extent/2 to center + extent/2
        offset = (u[0] - 0.5)[:, None] * np.asarray(shape.extent, dtype=float)
    return center + offset


def cone_directions(axis, spread_deg, seed, index, stream=0, draws=None):
    """(n, 3) unit directions uniform on the cap of half-angle spread_deg about axis."""
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    cos_max = math.cos(math.radians(spread_deg))
    draws = draws or Draws(seed, index)
    z = 1.0 - draws(stream) * (1.0 - cos_max)
    phi = 2 * math.pi * draws(stream + 1)
    r = np.sqrt(np.maximum(0.0, 1.0 - z * z))
    a, b = _basis(axis)
    return (r * np.cos(phi))[:, None] * a + (r * np.sin(phi))[:, None] * b + z[:, None] * axis


@dataclasses.dataclass(frozen=True)
class Velocity:
    """How fast particles are born (parameters): speed in m/s uniform in `speed` = (lo, hi) along a
    direction uniform on the cap of half-angle `spread` degrees about `direction` (normalised),
    plus `base` (3,) m/s added to every particle (e.g. the air they are born in)."""

    direction: tuple = (0.0, 1.0, 0.0)
    spread: float = 0.0
    speed: tuple = (0.0, 0.0)
    base: tuple = (0.0, 0.0, 0.0)

    def __post_init__(self):
        object.__setattr__(self, "direction", validate.unit_vector3("direction", self.direction))
        object.__setattr__(self, "spread", validate.scalar("spread", self.spread, low=0.0, high=180.0))
        object.__setattr__(self, "speed", _pair("speed", self.speed))
        object.__setattr__(self, "base", validate.vector3("base", self.base))

    def sample(self, seed, index, stream=20, draws=None, speed=None) -> np.ndarray:
        """(n, 3) velocities in m/s for spawn indices `index` (the base velocity not added);
        speed: (n,) m/s, each particle's own speed instead of the draw from the range."""
        lo, hi = self.speed
        draws = draws or Draws(seed, index)
        if speed is None:
            speed = lo + (hi - lo) * draws(stream)
        return cone_directions(self.direction, self.spread, seed, index, stream + 1, draws) * speed[:, None]


@dataclasses.dataclass(frozen=True)
class Birth:
    """What particles are born with (parameters).

    life: (lo, hi) s, 0 < lo <= hi (inf: immortal). mass: kg > 0. tints: linear RGB colours picked
    from at random (the pool's tint column, and its color column at birth); None: white.
    radius: (lo, hi) m, uniform (the pool's size column, and birth_size); None: the column's
    default 0.01 m. tumble: rad/s, for pools with orientation and angvel columns: a uniformly
    random orientation and an angular velocity of tumble x (0.5 to 1.5) about a random axis
    (body frame), turned on by that spin for the particle's age at spawning.
    """

    life: tuple = (1.0, 1.0)
    mass: float = 1.0
    tints: tuple | None = None
    radius: tuple | None = None
    tumble: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "life", _pair("life", self.life, low=0.0, low_open=True, allow_inf=True))
        object.__setattr__(self, "mass", validate.scalar("mass", self.mass, low=1.0 / validate.LIMIT))
        if self.tints is not None:
            try:
                rows = np.asarray(self.tints, dtype=float).reshape(-1, 3)
            except (TypeError, ValueError):
                raise ParameterError(
                    f"tints={self.tints!r} is not allowed; use linear RGB colours ((r, g, b), ...)"
                ) from None
            tints = validate.per_item("tints", rows, len(rows), width=3, low=0.0)
            object.__setattr__(self, "tints", tuple(tuple(float(c) for c in row) for row in tints))
        if self.radius is not None:
            object.__setattr__(self, "radius", _pair("radius", self.radius))
        object.__setattr__(self, "tumble", validate.scalar("tumble", self.tumble, low=0.0))


@dataclasses.dataclass(frozen=True)
class Flight:
    """How a particle moves between its birth and the moment it is spawned (parameters): under
    constant gravity g (m/s^2) and linear drag towards the air velocity w (m/s) with coupling
    k (1/s),

        a = g + k (w - v),   v_inf = w + g / k,
        v(t) = v_inf + (v0 - v_inf) e^(-k t),   x(t) = x0 + v_inf t + (v0 - v_inf)(1 - e^(-k t)) / k

    exactly (k = 0: v = v0 + g t, x = x0 + v0 t + g t^2 / 2). Give an emitter the flight of the
    forces its pool feels and sub-frame birth is exact for them; other forces are then left out
    for at most one frame. Particles with traits of their own coupling (Traits.coupling) fly
    with their own k_i in place of k."""

    gravity: tuple = (0.0, 0.0, 0.0)
    coupling: float = 0.0
    air: tuple = (0.0, 0.0, 0.0)

    def __post_init__(self):
        object.__setattr__(self, "gravity", validate.vector3("gravity", self.gravity))
        object.__setattr__(self, "coupling", validate.scalar("coupling", self.coupling, low=0.0))
        object.__setattr__(self, "air", validate.vector3("air", self.air))

    def fly(self, pos: np.ndarray, vel: np.ndarray, t: np.ndarray, coupling=None):
        """(positions, velocities) after flying t s (t: (n,), pos and vel: (n, 3); t < 0 flies back);
        coupling: (n,) 1/s, > 0, each particle's own k instead of the flight's."""
        g = np.asarray(self.gravity, dtype=float)
        t = np.asarray(t, dtype=float)[:, None]
        if coupling is None and self.coupling == 0.0:
            return pos + vel * t + 0.5 * g * t * t, vel + g * t
        k = float(self.coupling) if coupling is None else np.asarray(coupling, dtype=float)[:, None]
        v_inf = np.asarray(self.air, dtype=float) + g / k
        decay = -np.expm1(-k * t)  # 1 - e^(-k t), accurate for small k t
        return pos + v_inf * t + (vel - v_inf) * decay / k, vel - (vel - v_inf) * decay


@dataclasses.dataclass(frozen=True)
class Traits:
    """Per-particle values an emitter's traits give n particles at birth (None: the emitter's own).

    An Emitter's `traits` is an object with `columns`, the pool columns its values need, and
    `draw(u) -> Traits` for u, (n,) uniform numbers in [0, 1), one per particle (fx.rng of the
    emitter's seed, the spawn index and TRAIT_STREAM): a pure function of u, so the same seed
    gives the same particles.

    speed: (n,) m/s, instead of the Velocity's speed draw (its direction and base still apply).
    coupling: (n,) 1/s, > 0, each particle's own k: its Flight uses it, and the pool's coupling
        column gets k / flight.coupling (a Wind with per_particle pulls with its coupling times
        that: give it the flight's coupling, the largest k).
    size: (n,) m, the pool's size column (and birth_size). brightness: (n,) unitless, >= 0,
        multiplies the colour column at birth (the tint keeps the emitter's colour).
    """

    speed: np.ndarray | None = None
    coupling: np.ndarray | None = None
    size: np.ndarray | None = None
    brightness: np.ndarray | None = None


@dataclasses.dataclass(frozen=True)
class Burst:
    """`count` particles at `time` s, repeated `cycles` times every `interval` s, each cycle firing
    with `probability` (drawn from the emitter's random stream, so the same seed fires the same)."""

    time: float = 0.0
    count: int = 10
    cycles: int = 1
    interval: float = 1.0
    probability: float = 1.0

    def __post_init__(self):
        validate.scalar("burst time", self.time)
        validate.integer("burst count", self.count, low=0)
        validate.integer("burst cycles", self.cycles, low=1)
        validate.scalar("burst interval", self.interval, low=0.0, low_open=True)
        validate.scalar("burst probability", self.probability, low=0.0, high=1.0)


class Emitter:
    """One source of particles into one pool (parameters + counters: spawned, dropped, carry).

    pool: the fx.Particles it spawns into. name: how the scene, snapshots and tests call it (an
    identifier, unique in its scene). key: an integer that makes its random streams its own (keep
    it when editing a scene, and existing particles keep their draws). seed: the scene's seed.
    rate: particles/s. bursts: Burst list. shape, velocity, birth: see Shape, Velocity, Birth.
    flight: how particles move from their birth to their spawning (straight lines by default).
    triggers: fx.triggers.OnDeath / OnCollision / Trail: particles born from other particles'
    events, which a Scene fires every frame. traits: per-particle values from one draw each
    (see Traits), or None.
    """

    def __init__(
        self,
        pool,
        name: str,
        *,
        key: int,
        seed: int = 0,
        rate: float = 0.0,
        bursts=(),
        shape: Shape = Shape(),
        velocity: Velocity = Velocity(),
        birth: Birth = Birth(),
        flight: Flight = Flight(),
        triggers=(),
        traits=None,
    ):
        columns = getattr(pool, "columns", None)
        if columns is None:
            raise ParameterError(f"pool={pool!r} is not allowed; pass an fx.Particles pool")
        if not isinstance(name, str) or not name.isidentifier():
            raise ParameterError(f"name={name!r} is not allowed; use a short identifier such as 'sparks'")
        self.pool, self.name = pool, name
        self.seed = int(hash_u32_np(validate.seed("seed", seed), validate.integer("key", key, low=0), 7))
        self.rate = validate.scalar("rate", rate, low=0.0)
        self.bursts = tuple(_typed("bursts entry", b, Burst) for b in bursts)
        self.shape = _typed("shape", shape, Shape)
        self.velocity = _typed("velocity", velocity, Velocity)
        self.birth = _check_birth(_typed("birth", birth, Birth), columns)
        self.flight = _typed("flight", flight, Flight)
        self.triggers = tuple(triggers)
        self.traits = _check_traits(traits, columns, self.flight)
        self.spawned = 0
        self.dropped = 0
        self._carry = 0.0

    def __repr__(self) -> str:
        return f"Emitter({self.name!r}, pool={self.pool.name!r}, rate={self.rate:g}, spawned={self.spawned})"

    def counters(self) -> dict:
        """The emitter's state, for snapshots: particles spawned and dropped, the carried fraction."""
        return {"spawned": self.spawned, "dropped": self.dropped, "carry": self._carry}

    def set_counters(self, counters: dict) -> None:
        self.spawned, self.dropped = int(counters["spawned"]), int(counters["dropped"])
        self._carry = float(counters["carry"])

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
                if t0 - 1e-9 <= t < t0 + dt - 1e-9 and self._fires(burst, k, cycle):
                    times.append(np.full(burst.count, max(t, t0)))
        return np.concatenate(times) if times else np.zeros(0)

    def _fires(self, burst: Burst, k: int, cycle: int) -> bool:
        return burst.probability >= 1.0 or uniform_np(self.seed, cycle, _BURST_STREAM + k) < burst.probability

    def emit(self, t0: float, dt: float) -> np.ndarray:
        """Spawn the particles born during the frame [t0, t0 + dt) as they are at its end: call it
        after stepping that frame (a Scene does). Each has flown from its own birth time, so
        emission looks and moves the same at any frame rate; returns their ids."""
        births = self.birth_times(t0, dt)
        return self.spawn(len(births), since=t0 + dt - births)

    def spawn(
        self, n: int, *, origin=None, inherit=None, tint=None, since=0.0, velocity=None, velocities=None
    ) -> np.ndarray:
        """Add n particles now; returns their ids. Beyond capacity they are dropped and counted.

        origin: (3,) or (n, 3) m, instead of the shape's centre. inherit: (3,) or (n, 3) m/s added
        to each velocity (a parent's). velocity: a Velocity drawn from instead of the emitter's;
        velocities: (n, 3) m/s, exact velocities instead of any draw (a designed pattern).
        tint: (3,) or (n, 3) instead of a random pick. since: s >= 0, scalar or (n,), how long ago
        each was born: it starts where the emitter's Flight has carried it since, with age = since
        (the flight knows gravity and linear drag only: keep since within a frame).
        """
        since = np.broadcast_to(np.asarray(since, dtype=float), (max(n, 0),))
        room = self.pool.free_slots()
        if n > room:  # the last ones are dropped, with their per-particle values
            self.dropped += n - room
            origin, inherit, tint, velocities = (_first_rows(v, n, room) for v in (origin, inherit, tint, velocities))
            n = room
            since = since[:n]
        if n <= 0:
            return np.zeros(0, dtype=np.int64)
        index = self.spawned + np.arange(n)
        self.spawned += n
        s = self.seed
        draws = Draws(s, index, SPAWN_STREAMS)
        traits = self.traits.draw(draws(TRAIT_STREAM)) if self.traits is not None else Traits()
        pos = self.shape.sample(s, index, stream=10, center=origin, draws=draws)
        if velocities is None:
            drawn_from = self.velocity if velocity is None else velocity
            vel = drawn_from.sample(s, index, stream=20, draws=draws, speed=traits.speed)
            if inherit is not None:
                vel = vel + np.asarray(inherit, dtype=float)
            if any(drawn_from.base):
                vel = vel + np.asarray(drawn_from.base)
        else:
            vel = np.asarray(velocities, dtype=float)
        pos, vel = self.flight.fly(pos, vel, since, traits.coupling)
        lo, hi = self.birth.life
        life = lo + (hi - lo) * draws(30)
        columns = self._columns(draws, n, tint)
        if self.traits is not None:
            columns.update(_trait_columns(traits, columns, self.flight, self.pool.columns))
        ids = self.pool.add(pos=pos, vel=vel, mass=self.birth.mass, life=life, age=since, **columns)
        if self.birth.tumble > 0:
            self._tumble(ids, since)
        return ids

    def _columns(self, draws, n: int, tint) -> dict:
        """The optional columns of n particles born with the spawn indices of `draws`."""
        columns, have = {}, self.pool.columns
        if "tint" in have:
            tints = np.asarray(self.birth.tints or ((1.0, 1.0, 1.0),), dtype=float)
            pick = (draws(40) * len(tints)).astype(int) % len(tints)
            columns["tint"] = tints[pick] if tint is None else np.broadcast_to(tint, (n, 3))
            if "color" in have:
                columns["color"] = columns["tint"]
        if "size" in have:
            lo, hi = self.birth.radius or (0.01, 0.01)
            columns["size"] = lo + (hi - lo) * draws(50)
            if "birth_size" in have:
                columns["birth_size"] = columns["size"]
        return columns

    def _tumble(self, ids, since) -> None:
        """Uniform random orientations (Shoemake) and spins for freshly spawned particles, each
        turned on by its free spin since birth (q exp(w t / 2), body frame)."""
        s = self.seed
        u = [uniform_np(s, ids, 70 + k) for k in range(3)]
        a, b = np.sqrt(1 - u[0]), np.sqrt(u[0])
        quats = np.stack(
            [
                a * np.sin(2 * np.pi * u[1]),
                a * np.cos(2 * np.pi * u[1]),
                b * np.sin(2 * np.pi * u[2]),
                b * np.cos(2 * np.pi * u[2]),
            ],
            axis=1,
        )
        axis = np.stack([uniform_np(s, ids, 80 + k) - 0.5 for k in range(3)], axis=1)
        axis /= np.maximum(np.linalg.norm(axis, axis=1, keepdims=True), 1e-9)
        spins = axis * self.birth.tumble * (0.5 + uniform_np(s, ids, 90))[:, None]
        age = np.asarray(since[: len(ids)], dtype=self.pool.numpy_real).astype(float)  # the age as stored
        quats = quat.multiply_np(quats, quat.exp_np(spins * age[:, None]))
        self.pool.set_columns(self.pool.slots_of(ids), orientation=quats, angvel=spins)


def _typed(name: str, value, kind):
    if not isinstance(value, kind):
        raise ParameterError(f"{name}={value!r} is not allowed; use fx.emitters.{kind.__name__}(...)")
    return value


def _check_birth(birth: Birth, columns) -> Birth:
    """ParameterError for what the pool cannot hold: tints without a tint column, radii without a
    size column, a tumble without orientation and angvel columns."""
    needs = [
        ("tints", birth.tints is not None, ("tint",)),
        ("radius", birth.radius is not None, ("size",)),
        ("tumble", birth.tumble > 0, ("orientation", "angvel")),
    ]
    for name, given, wanted in needs:
        missing = [c for c in wanted if c not in columns]
        if given and missing:
            raise ParameterError(
                f"Birth({name}=...) needs the pool's {' and '.join(missing)} column"
                f"{'s' if len(missing) > 1 else ''}; it has: {', '.join(columns) or 'none'}"
            )
    return birth


def _check_traits(traits, columns, flight: Flight):
    """The traits object, if it names only columns the pool has (and a flight to share couplings)."""
    if traits is None:
        return None
    if not callable(getattr(traits, "draw", None)):
        raise ParameterError(f"traits={traits!r} is not allowed; use an object with draw(u) -> fx.emitters.Traits")
    missing = [c for c in getattr(traits, "columns", ()) if c not in columns]
    if missing:
        raise ParameterError(
            f"traits={traits!r} needs the pool's {' and '.join(missing)} column{'s' if len(missing) > 1 else ''};"
            f" it has: {', '.join(columns) or 'none'}"
        )
    if "coupling" in getattr(traits, "columns", ()) and flight.coupling <= 0.0:
        raise ParameterError(
            f"traits={traits!r} sets each particle's coupling; give the emitter a Flight with coupling > 0 (1/s),"
            " the largest one"
        )
    return traits


def _trait_columns(traits: Traits, columns: dict, flight: Flight, have) -> dict:
    """The pool columns the traits set: coupling as a share of the flight's, size, brightness x colour."""
    out = {}
    if traits.coupling is not None and "coupling" in have:
        out["coupling"] = np.asarray(traits.coupling, dtype=float) / flight.coupling
    if traits.size is not None and "size" in have:
        out["size"] = np.asarray(traits.size, dtype=float)
        if "birth_size" in have:
            out["birth_size"] = out["size"]
    if traits.brightness is not None and "color" in have:
        out["color"] = np.asarray(columns["color"], dtype=float) * np.asarray(traits.brightness, dtype=float)[:, None]
    return out


def _first_rows(value, n: int, keep: int):
    """value[:keep] if it has one row per particle (n rows), else value (shared by all)."""
    if value is None:
        return None
    array = np.asarray(value, dtype=float)
    return array[:keep] if array.ndim == 2 and len(array) == n else value
