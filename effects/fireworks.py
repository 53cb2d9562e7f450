"""Fireworks: rockets climb leaving spark trails and burst at their fuse time into patterns, over
a distant city skyline, leaving smoke that drifts in the wind.

Patterns: peony (a sphere of sparks), ring (a circle in a random plane), willow (slow, long-lived
gold sparks under heavy drag that droop), crossette (a few stars that each split in four). Sparks
take their rocket's colour from a palette, fade and flicker over their life and cool as black
bodies: colour = tint x blackbody(T(u)) (unit luminance, fx.blackbody), T falling from spark.hot
to spark.cool K evenly in mireds over u = age / life. They are drawn as motion-blur streaks with
bloom on a night-sky gradient. Each burst leaves smoke.puffs puffs of smoke (soft translucent
sprites under the additive sparks; smoke.puffs = 0: none) that drift towards the wind,
a = k (w - v) + buoyancy, grow over their life and are lit by their burst's colour while its
sparks burn (about a spark life), then fade to a dim, cool, moonlit grey. A render.Skyline (a
procedural city silhouette with lit windows against the horizon's glow, traced once for the
still camera) sets the scale (skyline.height = 0 and skyline.haze = 0: none). Each pool has its own
simulation because each has its own drag; all use the Exponential integrator (gravity + linear
drag, exact).
"""

import math
from typing import Literal

import numpy as np

import fx
from fx import blackbody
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
COOLING_KEYS = 9  # colour keys of a spark's cooling (blackbody colours at evenly spaced u)
SMOKE_COUPLING = 0.8  # 1/s, how fast smoke picks up the wind
SMOKE_RISE = (0.0, 0.08, 0.0)  # m/s^2, the buoyancy of warm smoke (gravity and lift nearly cancel)
SMOKE_WIND = (1.0, 0.0, -0.25)  # the wind's direction (normalised): across the view, a little away
MOONLIGHT = (0.62, 0.68, 0.8)  # linear RGB of smoke lit by the moon and the city: a cool grey
CITY_GLOW = (0.03, 0.018, 0.011)  # linear RGB of the city's light in the haze over the horizon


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
    hot: float = field(5500.0, "blackbody temperature of a spark at its birth", "K", ge=800.0, le=20000.0)
    cool: float = field(1800.0, "blackbody temperature of a spark at its death", "K", ge=800.0, le=20000.0)


class SmokeParams(Params):
    puffs: int = field(10, "smoke puffs per burst (0: no smoke)", "", ge=0, le=200, layout=True)
    life: float = field(6.0, "mean smoke puff life", "s", ge=0.5, le=30.0)
    size: float = field(1.4, "puff radius at birth", "m", gt=0.01, le=20.0)
    growth: float = field(2.2, "puff radius at the end of its life over its radius at birth", "", ge=0.1, le=10.0)
    spread: float = field(6.0, "puff speed at birth (they spread round the burst)", "m/s", ge=0.0, le=30.0)
    wind: float = field(1.5, "wind speed carrying the smoke", "m/s", ge=0.0, le=30.0)
    alpha: float = field(0.3, "peak opacity of a puff", "", ge=0.0, le=1.0)
    glow: float = field(0.08, "brightness of a puff lit by its burst's sparks", "", ge=0.0, le=10.0)
    moonlight: float = field(0.05, "brightness of a puff once its burst is out", "", ge=0.0, le=10.0)


class SkylineParams(Params):
    distance: float = field(320.0, "distance of the nearest row of buildings", "m", gt=10.0, le=10000.0)
    height: float = field(26.0, "mean building height (0: no city)", "m", ge=0.0, le=500.0)
    width: float = field(16.0, "building cell width", "m", gt=1.0, le=500.0)
    windows: float = field(0.05, "fraction of windows lit", "", ge=0.0, le=1.0)
    lights: float = field(0.25, "brightness of a lit window", "", ge=0.0, le=20.0)
    haze: float = field(1.0, "brightness of the city's glow over the horizon (0: none)", "", ge=0.0, le=20.0)


class LookParams(Params):
    bloom: float = field(0.8, "bloom strength", "", ge=0.0, le=5.0)
    exposure: float = field(1.0, "exposure multiplier", "", gt=0.0, le=20.0)


class FireworksParams(Params):
    """Parameters of the fireworks preset."""

    launch: LaunchParams = LaunchParams()
    burst: BurstParams = BurstParams()
    spark: SparkParams = SparkParams()
    smoke: SmokeParams = SmokeParams()
    skyline: SkylineParams = SkylineParams()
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
    sizes["smoke"] = max(4, rockets * params.smoke.puffs)
    # every pool with the smoke's columns (it grows): pools of one column set share an arena, and so one
    # compiled copy of its kernels (two fewer to compile at start-up than an arena of the smoke's own)
    columns = ["tint", "color", "size", "birth_size"]
    return {name: fx.Particles(size, columns=columns, name=name) for name, size in sizes.items()}


def _drag_rates(params: FireworksParams) -> dict:
    """1/s, each pool's linear drag towards still air."""
    drag = params.spark.drag
    return {"rockets": 0.25, "stars": drag, "sparks": drag, "willows": 2.0 * drag + 0.4, "trails": 2.5}


def smoke_wind(params: FireworksParams) -> tuple:
    """m/s, the air's velocity the smoke drifts towards."""
    direction = np.asarray(SMOKE_WIND) / np.linalg.norm(SMOKE_WIND)
    return tuple((params.smoke.wind * direction).tolist())


def _flights(params: FireworksParams) -> dict:
    """How each pool moves (gravity and linear drag towards its air), for exact sub-frame births."""
    flights = {name: Flight(GRAVITY, rate) for name, rate in _drag_rates(params).items()}
    flights["smoke"] = Flight(SMOKE_RISE, SMOKE_COUPLING, smoke_wind(params))
    return flights


def _simulation(pool, flight: Flight, dt: float, integrator):
    # the drag is always there (rate 0: none), so every drag rate runs the same compiled kernel
    forces = [fx.Gravity(flight.gravity), fx.Wind(flight.air, coupling=flight.coupling)]
    return ACCURACY.simulation(pool, forces, dt, integrator)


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
        _smoke_emitter(pools, params, seed, flights),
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


def _smoke_emitter(pools: dict, params: FireworksParams, seed: int, flights: dict) -> Emitter:
    """smoke.puffs puffs where each rocket bursts, flying out at up to smoke.spread m/s plus a
    tenth of the rocket's velocity, in its sparks' colour (the smoke's look lights them with it):
    the rocket's, a willow's gold."""
    smoke, patterns = params.smoke, params.burst.patterns

    def willow(is_willow):
        return lambda rocket: (patterns[int(rocket["id"]) % len(patterns)] == "willow") == is_willow

    rockets = dict(parents=pools["rockets"], count=smoke.puffs, inherit=0.1, flight=flights["rockets"])
    return Emitter(
        pools["smoke"],
        "smoke",
        key=6,
        seed=seed,
        velocity=Velocity(spread=180.0, speed=(0.3 * smoke.spread, smoke.spread)),
        birth=Birth(life=(0.8 * smoke.life, 1.2 * smoke.life), radius=(0.7 * smoke.size, 1.3 * smoke.size)),
        flight=flights["smoke"],
        triggers=[
            OnDeath(when=willow(False), inherit_tint=True, **rockets),
            OnDeath(when=willow(True), tint=WILLOW_TINT, **rockets),
        ],
    )


def _smoke_look(pool, params: FireworksParams, seed: int) -> LifeLook:
    """Smoke over its life: it billows from 0.4 of its birth radius to it within a tenth of its
    life, then grows to smoke.growth times it; it is lit by its burst's colour, at smoke.glow
    once the stars have made smoke, dimming as the sparks do, until the last spark is out
    (u = 1.1 spark.life / smoke.life), then by moonlight, a dim cool grey at smoke.moonlight
    that fades towards the sky by its death."""
    smoke = params.smoke
    out = min(1.1 * params.spark.life / smoke.life, 0.9)  # u when the burst's last sparks die
    fade = min(1.6 * out, 0.95)  # u when the burst's light has gone
    glow, moon = smoke.glow, smoke.moonlight
    brightness = ((0.0, 0.5 * glow), (0.15 * out, glow), (0.5 * out, 0.6 * glow), (out, 0.35 * glow))
    brightness += ((fade, moon), (1.0, 0.3 * moon))
    tint = ((0.0, 1.0), (out, 1.0), (fade, 0.0))  # how much of the burst's colour lights it
    grey = tuple(c / (np.dot(MOONLIGHT, blackbody.LUMINANCE)) for c in MOONLIGHT)
    color = ((0.0, (1.0, 1.0, 1.0)), (out, (1.0, 1.0, 1.0)), (fade, grey))
    size = ((0.0, 0.4), (0.1, 1.0), (1.0, smoke.growth))
    return LifeLook(pool, brightness, 0.0, seed, color, size=size, tint=tint)


def _looks(pools: dict, params: FireworksParams, seed: int) -> list:
    """Colour over life: sparks flash, fade and cool from white-hot to red; willows glow long;
    stars and rockets burn; smoke (see _smoke_look)."""
    flicker, spark = params.spark.flicker, params.spark
    embers = blackbody.cooling_keys(spark.hot, spark.cool, COOLING_KEYS)
    return [
        LifeLook(pools["sparks"], ((0.0, 2.2), (0.08, 1.0), (0.65, 0.55), (1.0, 0.0)), flicker, seed, embers),
        LifeLook(pools["willows"], ((0.0, 1.2), (0.3, 0.7), (1.0, 0.0)), flicker * 0.6, seed + 1),
        LifeLook(pools["stars"], ((0.0, 2.0), (1.0, 1.4)), 0.2, seed + 2),
        LifeLook(pools["trails"], ((0.0, 1.0), (1.0, 0.0)), 0.5, seed + 3),
        LifeLook(pools["rockets"], ((0.0, 2.5), (1.0, 2.5)), 0.3, seed + 4),
        _smoke_look(pools["smoke"], params, seed + 5),
    ]


def build_scene(params: FireworksParams, seed: int = 0, fps: float = 30.0, integrator=None) -> fx.Scene:
    dt = 1.0 / fps
    pools = _pools(params)
    flights = _flights(params)
    sims = [_simulation(pools[name], flight, dt, integrator) for name, flight in flights.items()]
    return fx.Scene(sims, _emitters(pools, params, seed, flights), after_frame=_looks(pools, params, seed), fps=fps)


def build_view(params: FireworksParams, scene: fx.Scene):
    import render  # here, not at the top: simulating a preset never loads the renderer

    spark, smoke, city, pools = params.spark, params.smoke, params.skyline, scene.pools()
    own = render.PER_PARTICLE
    skyline = render.Skyline(
        distance=city.distance,
        height=city.height,
        width=city.width,
        windows=city.windows,
        window_brightness=city.lights,
        haze=tuple(city.haze * c for c in CITY_GLOW),
        seed=7,
    )
    layers = [skyline]
    if smoke.puffs:
        layers.append(render.Sprites(pools["smoke"], color=own, alpha=smoke.alpha, radius=own))
    layers += [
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
    pools=("rockets", "stars", "sparks", "willows", "trails", "smoke"),
    emitters=("rockets", "trails", "sparks", "smoke", "willows", "stars"),
    looks={
        "smoke": {"off": {"smoke.puffs": 0}},
        "skyline": {"off": {"skyline.height": 0.0, "skyline.haze": 0.0}},
    },
)
