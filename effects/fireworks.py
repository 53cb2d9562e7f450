"""Fireworks: rockets climb leaving spark trails and burst at their fuse time into patterns.

Patterns: peony (a sphere of sparks), ring (a circle in a random plane), willow (slow, long-lived
gold sparks under heavy drag that droop), crossette (a few stars that each split in four). Sparks
take their rocket's colour from a palette, fade and flicker over their life, and are drawn as
motion-blur streaks with bloom on a night-sky gradient. Each pool has its own simulation because
each has its own drag; all use the Exponential integrator (gravity + linear drag, exact).
"""

import math
from typing import Literal

import numpy as np

import fx
import render
from fx.emitters import Burst, DeathWatch, Emitter, Flight, LifeLook, cone_directions
from fx.params import Params, field
from effects._common import choice as _choice

PALETTES = {
    "classic": ((3.0, 0.55, 0.15), (0.4, 1.1, 3.0), (2.6, 2.2, 0.6), (2.6, 0.35, 1.8), (0.5, 2.6, 0.9)),
    "gold": ((3.0, 1.8, 0.5), (2.6, 1.3, 0.3), (3.0, 2.4, 1.2)),
    "ice": ((0.5, 1.4, 3.0), (1.6, 2.2, 3.0), (0.9, 0.9, 3.0)),
}
PATTERNS = ("peony", "ring", "willow", "crossette")


class LaunchParams(Params):
    interval: float = field(0.55, "time between launches", "s", gt=0.05, le=10.0)
    count: int = field(2, "rockets per launch", "", ge=1, le=8)
    salvos: int = field(6, "number of launches", "", ge=1, le=100)
    speed: float = field(30.0, "rocket launch speed", "m/s", ge=5.0, le=80.0)
    spread: float = field(8.0, "launch cone half-angle", "deg", ge=0.0, le=45.0)
    width: float = field(24.0, "width of the launch line", "m", ge=0.0, le=200.0)
    fuse: float = field(1.4, "mean fuse time (rockets burst then)", "s", ge=0.3, le=5.0)


class BurstParams(Params):
    count: int = field(260, "sparks per burst (stars for crossette)", "", ge=1, le=5000)
    speed: float = field(15.0, "spark speed at the burst", "m/s", ge=1.0, le=60.0)
    patterns: list[Literal["peony", "ring", "willow", "crossette"]] = field(
        ["peony", "ring", "willow", "crossette"], "patterns, cycled through by rocket", "", min_length=1)
    palette: Literal["classic", "gold", "ice"] = field("classic", "colour palette", "")


class SparkParams(Params):
    life: float = field(1.6, "spark life", "s", ge=0.1, le=10.0)
    drag: float = field(1.3, "spark drag rate (velocity decays as e^(-drag t))", "1/s", ge=0.0, le=20.0)
    flicker: float = field(0.45, "flicker depth", "", ge=0.0, le=1.0)
    size: float = field(0.05, "spark radius", "m", ge=0.001, le=1.0)
    energy: float = field(2.0, "light per spark", "", ge=0.0, le=100.0)


class LookParams(Params):
    bloom: float = field(0.8, "bloom strength", "", ge=0.0, le=5.0)
    exposure: float = field(1.0, "exposure multiplier", "", gt=0.0, le=20.0)


class FireworksParams(Params):
    """Parameters of the fireworks preset."""

    launch: LaunchParams = LaunchParams()
    burst: BurstParams = BurstParams()
    spark: SparkParams = SparkParams()
    look: LookParams = LookParams()


DEFAULT_FRAMES = 120
# Accuracy at frame rate (fx bench): TOLERANCE_M is the largest position error accepted for any
# spark at a frame time (0.15 px at the default camera, 0.14 m a pixel); INTEGRATOR and SUBSTEPS
# are the cheapest choice that meets it, and the test suite checks they still are.
TOLERANCE_M = 0.02
INTEGRATOR, SUBSTEPS = "exponential", "auto"


def build(params: FireworksParams, seed: int = 0, fps: float = 30.0, integrator=None) -> render.Scene:
    dt = 1.0 / fps
    launch, burst, spark = params.launch, params.burst, params.spark
    max_rockets = launch.count * launch.salvos
    rockets = fx.Particles(max(4, max_rockets), columns=["tint", "color"], name="rockets")
    stars = fx.Particles(max(4, max_rockets * 16), columns=["tint", "color"], name="stars")
    sparks = fx.Particles(max_rockets * burst.count + 64, columns=["tint", "color"], name="sparks")
    willows = fx.Particles(max(64, max_rockets * burst.count), columns=["tint", "color"], name="willows")
    trails = fx.Particles(4000, columns=["tint", "color"], name="trails")

    gravity = (0.0, -9.81, 0.0)
    drag_rates = {rockets: 0.25, stars: spark.drag, sparks: spark.drag, willows: 2.0 * spark.drag + 0.4, trails: 2.5}
    flights = {pool: Flight(gravity, rate) for pool, rate in drag_rates.items()}  # exact sub-frame births

    def drag(rate):
        return fx.Wind((0.0, 0.0, 0.0), coupling=rate) if rate > 0 else fx.Gravity((0.0, 0.0, 0.0))

    sims = [fx.Simulation(pool, forces=[fx.Gravity(gravity), drag(rate)], dt=dt, **_choice(integrator, INTEGRATOR, SUBSTEPS))
            for pool, rate in drag_rates.items()]
    palette = PALETTES[burst.palette]
    rocket_emitter = Emitter(
        rockets, key=1, seed=seed, shape="line", center=(0.0, 0.0, 0.0), size=(launch.width, 0.0, 4.0),
        bursts=[Burst(time=0.05, count=launch.count, cycles=launch.salvos, interval=launch.interval)],
        direction=(0, 1, 0), spread=launch.spread, speed=(0.92 * launch.speed, 1.05 * launch.speed),
        life=(0.85 * launch.fuse, 1.15 * launch.fuse), tints=palette, flight=flights[rockets])
    spark_emitters = {name: Emitter(pool, key=key, seed=seed, life=life, spread=180.0, flight=flights[pool])
                      for name, pool, key, life in (("sparks", sparks, 2, (0.75 * spark.life, 1.1 * spark.life)),
                                                    ("willow", willows, 3, (1.6 * spark.life, 2.2 * spark.life)),
                                                    ("stars", stars, 4, (0.55, 0.7)))}
    trail_emitter = Emitter(trails, key=5, seed=seed, spread=180.0, speed=(0.0, 1.5), life=(0.35, 0.7),
                            tints=((2.4, 1.2, 0.4),), flight=flights[trails])
    trail_per_frame = max(1, int(round(110 * dt)))  # ~110 trail sparks per rocket per second
    rocket_deaths, star_deaths = DeathWatch(rockets), DeathWatch(stars)
    embers = ((0.0, (1.0, 1.0, 1.0)), (0.6, (1.0, 0.95, 0.9)), (1.0, (1.0, 0.55, 0.3)))  # sparks redden as they cool
    looks = [LifeLook(sparks, ((0.0, 2.2), (0.08, 1.0), (0.65, 0.55), (1.0, 0.0)), spark.flicker, seed, embers),
             LifeLook(willows, ((0.0, 1.2), (0.3, 0.7), (1.0, 0.0)), spark.flicker * 0.6, seed + 1),
             LifeLook(stars, ((0.0, 2.0), (1.0, 1.4)), 0.2, seed + 2),
             LifeLook(trails, ((0.0, 1.0), (1.0, 0.0)), 0.5, seed + 3),
             LifeLook(rockets, ((0.0, 2.5), (1.0, 2.5)), 0.3, seed + 4)]
    def burst_at(row_pos, row_vel, tint, pattern, rocket_index, since):
        """Burst `since` s ago at row_pos (where the rocket died) with its velocity row_vel."""
        n = burst.count
        if pattern == "ring":
            emitter = spark_emitters["sparks"]
            normal = cone_directions((0, 1, 0), 60.0, emitter.seed, [rocket_index], stream=60)[0]
            a = np.cross(normal, [1.0, 0.0, 0.0])
            a /= np.linalg.norm(a)
            b = np.cross(normal, a)
            phi = 2 * math.pi * (np.arange(n) + 0.5) / n
            dirs = np.cos(phi)[:, None] * a + np.sin(phi)[:, None] * b
            _spawn_moving(emitter, n, row_pos, row_vel * 0.3 + dirs * burst.speed, tint, since)
        elif pattern == "willow":
            emitter = spark_emitters["willow"]
            emitter.speed = (0.55 * burst.speed, 0.75 * burst.speed)
            emitter.spawn(n, origin=row_pos, velocity=row_vel * 0.3, tint=(2.9, 1.7, 0.45), since=since)
        elif pattern == "crossette":
            emitter = spark_emitters["stars"]
            emitter.speed = (0.7 * burst.speed, 0.8 * burst.speed)
            emitter.spawn(max(4, n // 24), origin=row_pos, velocity=row_vel * 0.3, tint=tint, since=since)
        else:  # peony
            emitter = spark_emitters["sparks"]
            emitter.speed = (0.85 * burst.speed, 1.0 * burst.speed)
            emitter.spawn(n, origin=row_pos, velocity=row_vel * 0.3, tint=tint, since=since)

    trail_since = (np.arange(trail_per_frame) + 0.5) / trail_per_frame * dt  # spread over the frame: no beads

    def before_frame(scene):
        rocket_deaths.before()
        star_deaths.before()

    def split_star(pos, vel, tint, since):
        """A crossette star ends in four sparks, sideways and up/down from its path."""
        speed = 0.45 * burst.speed
        sideways = np.cross(vel, [0.0, 0.0, 1.0])
        sideways = sideways / max(np.linalg.norm(sideways), 1e-9)
        up = np.cross([0.0, 0.0, 1.0], sideways)
        dirs = np.array([sideways, -sideways, up, -up])
        _spawn_moving(spark_emitters["sparks"], 4, pos, vel * 0.5 + dirs * speed, tint, since)

    def after_frame(scene):
        dead_stars = star_deaths.deaths()  # first: a rocket's crossette below may reuse their slots
        dead_rockets = rocket_deaths.deaths()
        # every death of the frame in the order it happened: sparks get the same ids at any frame rate
        events = sorted([(-since, 0, k) for k, since in enumerate(dead_rockets["since"])] +
                        [(-since, 1, k) for k, since in enumerate(dead_stars["since"])])
        for _, kind, k in events:
            dead, pool = (dead_rockets, rockets) if kind == 0 else (dead_stars, stars)
            since = dead["since"][k]
            where, speed = _flown_back(flights[pool], dead["pos"][k], dead["vel"][k], since)
            if kind == 0:
                rocket_id = int(dead["id"][k])
                burst_at(where, speed, dead["tint"][k], burst.patterns[rocket_id % len(burst.patterns)], rocket_id, since)
            else:
                split_star(where, speed, dead["tint"][k], since)
        rocket_emitter.emit(scene.time - dt, dt)
        # trails: every rocket of the frame (those that died in it too, up to their death), sparks born
        # along its path in birth order, then by rocket: the same ids at any frame rate
        flying = {name: np.concatenate([rockets.state()[name], dead_rockets[name]]) for name in ("id", "pos", "vel", "age")}
        died = np.concatenate([np.zeros(len(flying["id"]) - len(dead_rockets["id"])), dead_rockets["since"]])
        order = np.argsort(flying["id"], kind="stable")
        flying, died = {name: values[order] for name, values in flying.items()}, died[order]
        if len(flying["id"]):
            since = np.repeat(trail_since[::-1], len(flying["id"]))
            rows = np.tile(np.arange(len(flying["id"])), trail_per_frame)
            born = (since <= flying["age"][rows]) & (since >= died[rows])  # while the rocket flew
            origins, rocket_vel = flights[rockets].fly(flying["pos"][rows][born], flying["vel"][rows][born], -since[born])
            trail_emitter.spawn(len(origins), origin=origins, velocity=rocket_vel * 0.15, since=since[born])
        for look in looks:
            look.apply(scene.frame)

    layers = [
        render.Layer(trails, "points", color="column", energy=0.35 * spark.energy, size=0.03),
        render.Layer(sparks, "streaks", color="column", energy=spark.energy, size=spark.size, shutter=0.6),
        render.Layer(willows, "streaks", color="column", energy=0.7 * spark.energy, size=spark.size, shutter=0.9),
        render.Layer(stars, "streaks", color="column", energy=3.0 * spark.energy, size=1.5 * spark.size),
        render.Layer(rockets, "streaks", color="column", energy=2.0 * spark.energy, size=1.5 * spark.size, shutter=0.8),
    ]
    camera = render.Camera(eye=(0.0, 15.0, 46.0), target=(0.0, 26.0, 0.0), fov=58.0)
    look = render.Look(background=((0.006, 0.006, 0.02), (0.0, 0.0, 0.003)), bloom=params.look.bloom,
                       bloom_threshold=0.35, exposure=params.look.exposure)
    scene = render.Scene(sims, layers, camera, look, fps=fps, before_frame=[before_frame],
                         after_frame=[after_frame])
    scene.emitters = [rocket_emitter, trail_emitter, *spark_emitters.values()]
    return scene


def _flown_back(flight, pos, vel, since):
    """Where and how fast a particle that died `since` s ago was then: its flight run backwards."""
    where, speed = flight.fly(np.asarray([pos], dtype=float), np.asarray([vel], dtype=float), [-since])
    return where[0], speed[0]


def _spawn_moving(emitter, n, origin, velocities, tint, since):
    """Spawn n sparks born `since` s ago at origin with exact velocities (patterns with a designed
    shape): the emitter places them, then each gets its own velocity and flies from the origin."""
    ids = emitter.spawn(n, origin=origin, tint=tint)
    if len(ids):
        velocities = np.asarray(velocities, dtype=float)[: len(ids)]
        pos, vel = emitter.flight.fly(np.broadcast_to(origin, velocities.shape), velocities, np.full(len(ids), since))
        emitter.pool.update(emitter.pool.slots_of(ids), vel=vel, pos=pos, age=np.full(len(ids), since))
