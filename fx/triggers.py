"""Triggers: particles born from other particles' events (sub-emitters), declared on an Emitter.

    OnDeath(parents, count, ...)             where and when each parent dies
    OnCollision(parents, point, normal, ...) where each parent crosses a plane (it retires there)
    Trail(parents, rate, ...)                along each parent's path while it flies

A Scene fires them every frame after stepping (FrameEvents): it finds the frame's deaths and
crossings, then spawns for every event in the order the events happened (ties: the order the
parent pools are first named, then the parent's death order), so the children get the same ids
at any frame rate; trails are spawned after every emitter's own emission, from the parents alive
at the frame's end and those that died during it.
"""

import dataclasses
from collections.abc import Callable

import numpy as np

from fx import validate
from fx.emitters import Flight, Velocity
from fx.errors import ParameterError


def _check_parents(parents):
    if getattr(parents, "columns", None) is None:
        raise ParameterError(f"parents={parents!r} is not allowed; pass the fx.Particles pool of the parents")
    return parents


@dataclasses.dataclass(frozen=True, eq=False)
class OnDeath:
    """Spawn `count` children where and when each particle of `parents` dies (parameters).

    when: parent -> bool, which deaths fire this trigger (all by default); a parent is a dict of
    its row as it died (id, pos and vel then, age, life, mass, its optional columns, since).
    velocity: a Velocity the children are drawn from instead of the emitter's; pattern: (emitter,
    parent, count) -> (count, 3) m/s, exact velocities instead of any draw (a designed shape).
    inherit: the fraction of the parent's velocity the children keep (added to the drawn one).
    tint: the children's colour instead of the emitter's tints; inherit_tint: the parent's tint.
    flight: how the parents move (gravity and linear drag), to find where they were when they died.
    """

    parents: object
    count: int
    when: Callable | None = None
    velocity: Velocity | None = None
    pattern: Callable | None = None
    inherit: float = 0.0
    tint: tuple | None = None
    inherit_tint: bool = False
    flight: Flight = Flight()

    def __post_init__(self):
        _check_parents(self.parents)
        validate.integer("count", self.count, low=0)
        validate.scalar("inherit", self.inherit)
        if self.tint is not None:
            object.__setattr__(self, "tint", validate.vector3("tint", self.tint))
        if self.inherit_tint and "tint" not in self.parents.columns:
            raise ParameterError("inherit_tint=True needs the parents' tint column")


@dataclasses.dataclass(frozen=True, eq=False)
class OnCollision:
    """Retire each particle of `parents` that crosses the plane through `point` with normal
    `normal` (to the side it points away from) during a frame, and spawn `count` children on the
    plane where and when it crossed (its path taken as straight within the frame). velocity,
    inherit, tint: as for OnDeath."""

    parents: object
    count: int
    point: tuple = (0.0, 0.0, 0.0)
    normal: tuple = (0.0, 1.0, 0.0)
    velocity: Velocity | None = None
    inherit: float = 0.0
    tint: tuple | None = None

    def __post_init__(self):
        _check_parents(self.parents)
        validate.integer("count", self.count, low=0)
        validate.scalar("inherit", self.inherit)
        object.__setattr__(self, "point", validate.vector3("point", self.point))
        object.__setattr__(self, "normal", validate.unit_vector3("normal", self.normal))
        if self.tint is not None:
            object.__setattr__(self, "tint", validate.vector3("tint", self.tint))


@dataclasses.dataclass(frozen=True, eq=False)
class Trail:
    """Children born along the path of every particle of `parents` while it flies: `rate` per
    parent per second (rounded to a whole number a frame, at least one), evenly spaced in time,
    each keeping `inherit` of its parent's velocity then. flight: how the parents move."""

    parents: object
    rate: float
    inherit: float = 0.0
    flight: Flight = Flight()

    def __post_init__(self):
        _check_parents(self.parents)
        validate.scalar("rate", self.rate, low=0.0, low_open=True)
        validate.scalar("inherit", self.inherit)


class DeathWatch:
    """Finds the particles of a pool that died during a frame.

    before() starts the frame's watch; deaths() returns, for the particles retired since (by the
    kernels or by retire()), in the order they died (then by id), their rows as they died (every
    column; a retired slot keeps its last values until it is reused: call deaths() before
    anything is added to the pool) and "since": how long ago each died, age - life in s. The
    pool's books name the dead slots, so only their rows are read.
    """

    def __init__(self, pool):
        self.pool = pool

    def before(self) -> None:
        self.pool.take_deaths()

    def deaths(self) -> dict:
        columns = self.pool.rows(self.pool.take_deaths())
        since = np.maximum(columns["age"] - columns["life"], 0.0).astype(float)
        order = np.lexsort((columns["id"], -since))  # in the order they died: the same at any frame rate
        rows = {name: columns[name][order] for name in ("id", "pos", "vel", "mass", "age", "life")}
        rows.update({name: columns[name][order] for name in self.pool.columns})
        rows["since"] = since[order]
        return rows


@dataclasses.dataclass
class _Run:
    """Consecutive events that fire one trigger of one emitter: spawned in one call. rows: the
    parents' rows (deaths or crossings), events: the row of each event, in order."""

    emitter: object
    trigger: object
    rows: dict
    events: list = dataclasses.field(default_factory=list)


class FrameEvents:
    """The events of a scene's triggers, frame by frame (state: what the watches saw this frame)."""

    def __init__(self, emitters):
        self.emitters = list(emitters)
        self._on_death, watches = {}, {}  # parent pool id -> [(emitter, OnDeath)], DeathWatch
        for emitter in self.emitters:
            for trigger in emitter.triggers:
                if not isinstance(trigger, (OnDeath, OnCollision, Trail)):
                    raise ParameterError(
                        f"{emitter.name}: triggers entry {trigger!r} is not allowed; use "
                        f"fx.triggers.OnDeath, OnCollision or Trail"
                    )
                if isinstance(trigger, (OnDeath, Trail)):
                    watches.setdefault(id(trigger.parents), DeathWatch(trigger.parents))
                if isinstance(trigger, OnDeath):
                    self._on_death.setdefault(id(trigger.parents), []).append((emitter, trigger))
        self.watches = list(watches.values())
        self._deaths = {}

    def before(self) -> None:
        """At the start of a frame: remember who is alive."""
        for watch in self.watches:
            watch.before()

    def fire(self, dt: float) -> None:
        """After stepping a frame: spawn for every death and crossing, in the order they happened."""
        self._deaths = {id(watch.pool): watch.deaths() for watch in self.watches}
        events = []  # (-since, source order, row k, rows, [(emitter, trigger)])
        for order, watch in enumerate(self.watches):
            rows, fired = self._deaths[id(watch.pool)], self._on_death.get(id(watch.pool), [])
            events += [(-rows["since"][k], order, k, rows, fired) for k in range(len(rows["id"]))]
        order = len(self.watches)
        for emitter in self.emitters:
            for trigger in (t for t in emitter.triggers if isinstance(t, OnCollision)):
                rows = _crossings(trigger, dt)
                events += [(-rows["since"][k], order, k, rows, [(emitter, trigger)]) for k in range(len(rows["id"]))]
                order += 1
        events.sort(key=lambda event: event[:3])
        run = None
        for _, _, k, rows, fired in events:
            for emitter, trigger in fired:
                if getattr(trigger, "when", None) is not None and not trigger.when(_parent(rows, k)):
                    continue
                if run is None or run.trigger is not trigger:
                    _spawn(run)
                    run = _Run(emitter, trigger, rows)
                run.events.append(k)
        _spawn(run)

    def fire_trails(self, dt: float) -> None:
        """After every emitter's own emission: the trails of the frame."""
        for emitter in self.emitters:
            for trigger in emitter.triggers:
                if isinstance(trigger, Trail):
                    _trail(emitter, trigger, self._deaths[id(trigger.parents)], dt)


def _crossings(trigger: OnCollision, dt: float) -> dict:
    """The parents that crossed the trigger's plane this frame, retired, in crossing order: id,
    pos (on the plane where each crossed), vel, since (how long ago). The device finds and
    retires them; the rest is computed here in the pool's own float type, as they are stored."""
    pool = trigger.parents
    state = pool.take_behind(trigger.point, trigger.normal)
    real = pool.numpy_real
    n, point = np.asarray(trigger.normal, dtype=real), np.asarray(trigger.point, dtype=real)
    depth = (state["pos"] - point) @ n
    pos, vel = state["pos"], state["vel"]
    since = np.clip(depth / np.minimum(vel @ n, real(-1e-6)), 0.0, dt)  # straight back to the plane
    order = np.argsort(-since, kind="stable")
    pos, vel, since = pos[order], vel[order], since[order]
    where = pos - vel * since[:, None]
    where = where - ((where - point) @ n)[:, None] * n
    return {"id": state["id"][order], "pos": where, "vel": vel, "since": since}


def _parent(rows: dict, k: int) -> dict:
    """Event k's parent: its row as a dict of values."""
    return {name: values[k] for name, values in rows.items()}


def _spawn(run: _Run | None) -> None:
    """A run's children in one spawn: per event `count` of them (or as many as its pattern gives)
    where and how fast its parent was when the event happened, the parent's velocity times
    `inherit` (or the pattern's velocities), the parent's tint or the trigger's, and the event's since."""
    if run is None or not run.events:
        return
    trigger, rows, k = run.trigger, run.rows, np.asarray(run.events)
    pos, vel, since = rows["pos"][k], rows["vel"][k], rows["since"][k]
    if isinstance(trigger, OnDeath):  # where and how fast the parents were when they died
        pos, vel = trigger.flight.fly(np.asarray(pos, dtype=float), np.asarray(vel, dtype=float), -since)
    pattern = getattr(trigger, "pattern", None)
    if pattern is not None:
        patterns = [
            np.asarray(pattern(run.emitter, dict(_parent(rows, j), pos=pos[e], vel=vel[e]), trigger.count), dtype=float)
            for e, j in enumerate(run.events)
        ]
        counts = np.array([len(v) for v in patterns])
    else:
        counts = np.full(len(k), trigger.count)
    total = int(counts.sum())
    if not total:
        return
    options = dict(origin=np.repeat(pos, counts, axis=0), since=np.repeat(since, counts), velocity=trigger.velocity)
    tints = rows["tint"][k] if getattr(trigger, "inherit_tint", False) else None
    if tints is not None or trigger.tint is not None:
        options["tint"] = np.repeat(tints, counts, axis=0) if tints is not None else np.tile(trigger.tint, (total, 1))
    if pattern is not None:
        options["velocities"] = np.concatenate(patterns)
    elif trigger.inherit != 0.0:
        options["inherit"] = np.repeat(trigger.inherit * np.asarray(vel, dtype=float), counts, axis=0)
    run.emitter.spawn(total, **options)


def _trail(emitter, trigger: Trail, dead: dict, dt: float) -> None:
    """Children along every parent's path during the frame [t - dt, t): evenly spaced in time,
    earliest first, then by parent id; a parent that died in the frame trails up to its death."""
    per_frame = max(1, int(round(trigger.rate * dt)))
    parents = trigger.parents
    live = parents.rows(parents.live_slots(), extra=False)  # the core columns are all a trail needs
    flying = {name: np.concatenate([live[name], dead[name]]) for name in ("id", "pos", "vel", "age")}
    died = np.concatenate([np.zeros(len(live["id"])), dead["since"]])
    order = np.argsort(flying["id"], kind="stable")
    flying, died = {name: values[order] for name, values in flying.items()}, died[order]
    count = len(flying["id"])
    if not count:
        return
    offsets = (np.arange(per_frame) + 0.5) / per_frame * dt  # spread over the frame: no beads
    since = np.repeat(offsets[::-1], count)
    rows = np.tile(np.arange(count), per_frame)
    born = (since <= flying["age"][rows]) & (since >= died[rows])  # while the parent flew
    origins, velocity = trigger.flight.fly(flying["pos"][rows][born], flying["vel"][rows][born], -since[born])
    emitter.spawn(len(origins), origin=origins, inherit=velocity * trigger.inherit, since=since[born])
