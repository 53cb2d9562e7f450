"""Fireworks: rockets climb leaving spark trails and burst at their fuse time into patterns.

Patterns: peony (a sphere of sparks), ring (a circle in a random plane), willow (slow, long-lived
gold sparks under heavy drag that droop), crossette (a few stars that each split in four). Sparks
take their rocket's colour from a palette, fade, redden and flicker over their life, and are
drawn as motion-blur streaks with bloom on a night-sky gradient. Each pool has its own simulation
because each has its own drag; all use the Exponential integrator (gravity + linear drag, exact).
"""

import math
from typing import Literal

import numpy as np

import fx
from fx.emitters import Birth, Burst, Emitter, Flight, Shape, Velocity, cone_directions
from fx.looks import LifeLook
from fx.params import Params, field
from fx.triggers import OnDeath, Trail

PALETTES = {
    "classic": ((3.0, 0.55, 0.15), (0.4, 1.1, 3.0), (2.6, 2.2, 0.6), (2.6, 0.35, 1.8), (0.5, 2.6, 0.9)),
    "gold": ((3.0, 1.8, 0.5), (2.6, 1.3, 0.3), (3.0, 2.4, 1.2)),
    "ice": ((0.5, 1.4, 3.0), (1.6, 2.2, 3.0), (0.9, 0.9, 3.0)),
}
PATTERNS = ("peony", "ring", "willow", "crossette")
GRAVITY = (0.0, -9.81, 0.0)
WILLOW_TINT = (2.9, 1.7, 0.45)
EMBERS = ((0.0, (1.0, 1.0, 1.0)), (0.6, (1.0, 0.95, 0.9)), (1.0, (1.0, 0.55, 0.3)))  # sparks redden as they cool


class LaunchParams(Params):
    interval: float = field(0.55, "time between launches", "s", gt=0.05, le=10.0)
    count: int = field(2, "rockets per launch", "", ge=1, le=8, layout=True)
    salvos: int = field(6, "number of launches", "", ge=1, le=100, layout=True)
    speed: float = field(30.0, "rocket launch speed", "m/s", ge=5.0, le=80.0)
    spread: float = field(8.0, "launch cone half-angle", "deg", ge=0.0, le=45.0)
    width: float = field(24.0, "width of the launch line", "m", ge=0.0, le=200.0)
    fuse: float = field(1.4, "mean fuse time (rockets burst then)", "s", ge=0.3, le=5.0)


class BurstParams(Params):
    count: int = field(260, "sparks per burst (stars for crossette)", "", ge=1, le=5000, layout=True)
    speed: float = field(15.0, "spark speed at the burst", "m/s", ge=1.0, le=60.0)
    patterns: list[Literal["peony", "ring", "willow", "crossette"]] = field(
        ["peony", "ring", "willow", "crossette"], "patterns, cycled through by rocket", "", min_length=1
    )
    palette: Literal["classic", "gold", "ice"] = field("classic", "colour palette", "")


class SparkParams(Params):
    life: float = field(1.6, "spark life", "s", ge=0.1, le=10.0)
    drag: float = field(1.3, "spark drag rate (velocity decays as e^(-drag t))", "1/s", ge=0.0, le=20.0)
    flicker: float = field(0.45, "flicker depth", "", ge=0.0, le=1.0)
    size: float = field(0.05, "spark radius", "m", ge=0.001, le=1.0)
    energy: float = field(
        2.0, "light per spark (linear RGB summed over its pixels, 512 px frame)", "", ge=0.0, le=100.0
    )


class LookParams(Params):
    bloom: float = field(0.8, "bloom strength", "", ge=0.0, le=5.0)
    exposure: float = field(1.0, "exposure multiplier", "", gt=0.0, le=20.0)


class FireworksParams(Params):
    """Parameters of the fireworks preset."""

    launch: LaunchParams = LaunchParams()
    burst: BurstParams = BurstParams()
    spark: SparkParams = SparkParams()
    look: LookParams = LookParams()


# the largest position error accepted for any spark at a frame time: 0.15 px at the default camera
ACCURACY = fx.Accuracy(tolerance_m=0.02, integrator="exponential", substeps="auto")


def _pools(params: FireworksParams) -> dict:
    rockets = params.launch.count * params.launch.salvos
    sizes = {
        "rockets": max(4, rockets),
        "stars": max(4, rockets * 16),
        "sparks": rockets * params.burst.count + 64,
        "willows": max(64, rockets * params.burst.count),
        "trails": 4000,
    }
    return {name: fx.Particles(size, columns=["tint", "color"], name=name) for name, size in sizes.items()}


def _drag_rates(params: FireworksParams) -> dict:
    """1/s, each pool's linear drag towards still air."""
    drag = params.spark.drag
    return {"rockets": 0.25, "stars": drag, "sparks": drag, "willows": 2.0 * drag + 0.4, "trails": 2.5}


def _simulation(pool, rate: float, dt: float, integrator):
    # the drag is always there (rate 0: none), so every drag rate runs the same compiled kernel
    return ACCURACY.simulation(pool, [fx.Gravity(GRAVITY), fx.Wind((0.0, 0.0, 0.0), coupling=rate)], dt, integrator)


def ring(speed: float):
    """A ring burst's pattern: `count` sparks evenly round a circle at `speed` m/s, in a plane whose
    normal is drawn within 60 degrees of up for each rocket, plus 0.3 of the rocket's velocity."""

    def velocities(emitter, parent, count):
        normal = cone_directions((0, 1, 0), 60.0, emitter.seed, [parent["id"]], stream=60)[0]
        a = np.cross(normal, [1.0, 0.0, 0.0])
        a /= np.linalg.norm(a)
        b = np.cross(normal, a)
        phi = 2 * math.pi * (np.arange(count) + 0.5) / count
        dirs = np.cos(phi)[:, None] * a + np.sin(phi)[:, None] * b
        return parent["vel"] * 0.3 + dirs * speed

    return velocities


def split(speed: float):
    """A crossette star's end: four sparks at `speed` m/s sideways and up/down from its path, plus
    half the star's velocity."""

    def velocities(emitter, parent, count):
        vel = parent["vel"]
        sideways = np.cross(vel, [0.0, 0.0, 1.0])
        sideways = sideways / max(np.linalg.norm(sideways), 1e-9)
        up = np.cross([0.0, 0.0, 1.0], sideways)
        dirs = np.array([sideways, -sideways, up, -up])
        return vel * 0.5 + dirs * speed

    return velocities


def _emitters(pools: dict, params: FireworksParams, seed: int, flights: dict) -> list:
    launch, burst, life = params.launch, params.burst, params.spark.life
    n, speed = burst.count, burst.speed

    def pattern_is(name):
        return lambda rocket: burst.patterns[int(rocket["id"]) % len(burst.patterns)] == name

    def sphere(lo, hi):
        return Velocity(spread=180.0, speed=(lo * speed, hi * speed))

    rockets = dict(parents=pools["rockets"], flight=flights["rockets"])
    return [
        Emitter(
            pools["rockets"],
            "rockets",
            key=1,
            seed=seed,
            shape=Shape.line((0.0, 0.0, 0.0), (launch.width, 0.0, 4.0)),
            bursts=[Burst(time=0.05, count=launch.count, cycles=launch.salvos, interval=launch.interval)],
            velocity=Velocity((0, 1, 0), launch.spread, (0.92 * launch.speed, 1.05 * launch.speed)),
            birth=Birth(life=(0.85 * launch.fuse, 1.15 * launch.fuse), tints=PALETTES[burst.palette]),
            flight=flights["rockets"],
        ),
        Emitter(
            pools["trails"],
            "trails",
            key=5,
            seed=seed,
            velocity=Velocity(spread=180.0, speed=(0.0, 1.5)),
            birth=Birth(life=(0.35, 0.7), tints=((2.4, 1.2, 0.4),)),
            flight=flights["trails"],
            triggers=[Trail(rate=110.0, inherit=0.15, **rockets)],
        ),  # ~110 trail sparks per rocket per second
        Emitter(
            pools["sparks"],
            "sparks",
            key=2,
            seed=seed,
            velocity=Velocity(spread=180.0),
            birth=Birth(life=(0.75 * life, 1.1 * life)),
            flight=flights["sparks"],
            triggers=[
                OnDeath(
                    count=n,
                    when=pattern_is("peony"),
                    velocity=sphere(0.85, 1.0),
                    inherit=0.3,
                    inherit_tint=True,
                    **rockets,
                ),
                OnDeath(count=n, when=pattern_is("ring"), pattern=ring(speed), inherit_tint=True, **rockets),
                OnDeath(pools["stars"], 4, pattern=split(0.45 * speed), inherit_tint=True, flight=flights["stars"]),
            ],
        ),
        Emitter(
            pools["willows"],
            "willows",
            key=3,
            seed=seed,
            velocity=Velocity(spread=180.0),
            birth=Birth(life=(1.6 * life, 2.2 * life)),
            flight=flights["willows"],
            triggers=[
                OnDeath(
                    count=n,
                    when=pattern_is("willow"),
                    velocity=sphere(0.55, 0.75),
                    inherit=0.3,
                    tint=WILLOW_TINT,
                    **rockets,
                )
            ],
        ),
        Emitter(
            pools["stars"],
            "stars",
            key=4,
            seed=seed,
            velocity=Velocity(spread=180.0),
            birth=Birth(life=(0.55, 0.7)),
            flight=flights["stars"],
            triggers=[
                OnDeath(
                    count=max(4, n // 24),
                    when=pattern_is("crossette"),
                    velocity=sphere(0.7, 0.8),
                    inherit=0.3,
                    inherit_tint=True,
                    **rockets,
                )
            ],
        ),
    ]


def _looks(pools: dict, flicker: float, seed: int) -> list:
    """Colour over life: sparks flash, fade and redden; willows glow long; stars and rockets burn."""
    return [
        LifeLook(pools["sparks"], ((0.0, 2.2), (0.08, 1.0), (0.65, 0.55), (1.0, 0.0)), flicker, seed, EMBERS),
        LifeLook(pools["willows"], ((0.0, 1.2), (0.3, 0.7), (1.0, 0.0)), flicker * 0.6, seed + 1),
        LifeLook(pools["stars"], ((0.0, 2.0), (1.0, 1.4)), 0.2, seed + 2),
        LifeLook(pools["trails"], ((0.0, 1.0), (1.0, 0.0)), 0.5, seed + 3),
        LifeLook(pools["rockets"], ((0.0, 2.5), (1.0, 2.5)), 0.3, seed + 4),
    ]


def build_scene(params: FireworksParams, seed: int = 0, fps: float = 30.0, integrator=None) -> fx.Scene:
    dt = 1.0 / fps
    pools = _pools(params)
    rates = _drag_rates(params)
    flights = {name: Flight(GRAVITY, rate) for name, rate in rates.items()}  # exact sub-frame births
    sims = [_simulation(pools[name], rate, dt, integrator) for name, rate in rates.items()]
    return fx.Scene(
        sims, _emitters(pools, params, seed, flights), after_frame=_looks(pools, params.spark.flicker, seed), fps=fps
    )


def build_view(params: FireworksParams, scene: fx.Scene):
    import render  # here, not at the top: simulating a preset never loads the renderer

    spark, pools = params.spark, scene.pools()
    own = render.PER_PARTICLE
    layers = [
        render.Points(pools["trails"], color=own, energy=0.35 * spark.energy, radius=0.03),
        render.Streaks(pools["sparks"], color=own, energy=spark.energy, radius=spark.size, shutter=0.6),
        render.Streaks(pools["willows"], color=own, energy=0.7 * spark.energy, radius=spark.size, shutter=0.9),
        render.Streaks(pools["stars"], color=own, energy=3.0 * spark.energy, radius=1.5 * spark.size),
        render.Streaks(pools["rockets"], color=own, energy=2.0 * spark.energy, radius=1.5 * spark.size, shutter=0.8),
    ]
    camera = render.Camera(eye=(0.0, 15.0, 46.0), target=(0.0, 26.0, 0.0), fov=58.0)
    look = render.Look(
        background_top=(0.0, 0.0, 0.003),
        background_bottom=(0.006, 0.006, 0.02),
        bloom=params.look.bloom,
        bloom_threshold=0.35,
        exposure=params.look.exposure,
    )
    return render.View(layers, camera, look)


PRESET = fx.Preset(
    name="fireworks",
    summary="rockets with spark trails bursting into peony, ring, willow and crossette",
    params=FireworksParams,
    scene=build_scene,
    view=build_view,
    frames=120,
    accuracy=ACCURACY,
    bench=fx.BenchSample({"burst.count": 40, "launch.salvos": 3}, warm_frames=50),
    regression=fx.Regression(
        {"burst.count": 60, "launch.salvos": 2},
        frames=(30, 60),
        pos_atol=1e-4,
        vel_atol=1e-4,
        resume_at=44,
        fps_pos_atol=2e-4,
    ),
    pools=("rockets", "stars", "sparks", "willows", "trails"),
    emitters=("rockets", "trails", "sparks", "willows", "stars"),
)
