"""Rain: drops falling at terminal velocity under gusting wind, drawn as motion-blur streaks, that
splash where they hit the ground (a sub-emitter on collision), in a cool palette with depth.

A drop is pulled toward the air's velocity: a = g + k (w(t) - v). Its terminal velocity is
w + g / k, so k = g / fall_speed gives the wanted fall speed and the drops lean with the wind.
Gravity plus this linear pull is exactly what the Exponential integrator solves at any step.
"""

from typing import Literal

import fx
from fx.emitters import Birth, Emitter, Flight, Shape, Velocity
from fx.params import Params, field
from fx.triggers import OnCollision

G = 9.81
HEIGHT = 12.0  # m: drops are born this high, already at their terminal speed
FALLOFF = 7.0  # m from the camera: beyond it drops and splashes dim as (FALLOFF / depth)^2
COOL = ((0.55, 0.65, 0.85), (0.45, 0.55, 0.8), (0.7, 0.78, 0.95))


class DropParams(Params):
    rate: float = field(1400.0, "drops per second over the whole area", "1/s", ge=0.0, le=50000.0, layout=True)
    fall_speed: float = field(9.0, "terminal fall speed in still air", "m/s", ge=1.0, le=30.0, layout=True)
    area: float = field(26.0, "depth of the rain area (its width is 1.3 times that)", "m", gt=1.0, le=200.0)


class WindParams(Params):
    speed: float = field(3.0, "mean wind speed along +x", "m/s", ge=-30.0, le=30.0)
    gust: float = field(0.5, "gust strength (fraction of the wind speed)", "", ge=0.0, le=2.0)
    gust_frequency: float = field(0.3, "gust frequency", "Hz", gt=0.0, le=5.0)


class SplashParams(Params):
    count: int = field(4, "droplets per splash", "", ge=0, le=20, layout=True)
    speed: float = field(1.6, "droplet launch speed", "m/s", ge=0.0, le=10.0)


class RainLookParams(Params):
    exposure: float = field(1.0, "exposure multiplier", "", gt=0.0, le=20.0)
    energy: float = field(1.4, "light per drop (linear RGB summed over its pixels, 512 px frame)", "", ge=0.0, le=100.0)
    ground: Literal["wet", "dry", "off"] = field(
        "wet", "the ground: wet (it reflects the drops and splashes), dry, or none", "", layout=True
    )
    wetness: float = field(0.8, "how much of the light the wet ground reflects", "", ge=0.0, le=1.0)
    puddles: float = field(0.55, "fraction of the ground under standing water", "", ge=0.0, le=1.0)


class RainParams(Params):
    """Parameters of the rain preset."""

    drops: DropParams = DropParams()
    wind: WindParams = WindParams()
    splash: SplashParams = SplashParams()
    look: RainLookParams = RainLookParams()


# the largest position error accepted for any drop or droplet at a frame time: 0.25 px at the camera
ACCURACY = fx.Accuracy(tolerance_m=0.01, integrator="exponential", substeps="auto")


def build_scene(params: RainParams, seed: int = 0, fps: float = 30.0, integrator=None) -> fx.Scene:
    dt = 1.0 / fps
    d, w, sp = params.drops, params.wind, params.splash
    coupling = G / d.fall_speed
    fall_time = HEIGHT / d.fall_speed
    drops = fx.Particles(int(d.rate * (fall_time + 0.5)) + 256, columns=["tint", "color"], name="drops")
    splashes = fx.Particles(max(64, int(d.rate * sp.count * 0.5)), columns=["tint", "color"], name="splashes")
    wind = fx.Wind((w.speed, 0.0, 0.0), coupling=coupling, gust=w.gust, gust_frequency=w.gust_frequency)
    sims = [
        ACCURACY.simulation(drops, [fx.Gravity((0, -G, 0)), wind], dt, integrator),
        ACCURACY.simulation(splashes, [fx.Gravity((0, -G, 0))], dt, integrator),
    ]
    splash = Emitter(
        splashes,
        "splashes",
        key=2,
        seed=seed,
        velocity=Velocity((0, 1, 0), 60.0, (0.5 * sp.speed, sp.speed)),
        birth=Birth(life=(0.18, 0.35), tints=((0.8, 0.85, 1.0),)),
        flight=Flight((0.0, -G, 0.0)),
        triggers=[OnCollision(drops, sp.count)],
    )  # drops that reach the ground splash there
    # drops are born moving with the mean air, so they fall straight into their lean
    rain = Emitter(
        drops,
        "drops",
        key=1,
        seed=seed,
        rate=d.rate,
        shape=Shape.box((0.0, HEIGHT, -d.area / 2 + 6.0), (d.area * 1.3, 0.5, d.area)),
        velocity=Velocity((0, -1, 0), 0.0, (d.fall_speed, d.fall_speed), base=(w.speed, 0.0, 0.0)),
        birth=Birth(life=(3 * fall_time, 3 * fall_time), tints=COOL),
        flight=Flight((0.0, -G, 0.0), coupling, (w.speed, 0.0, 0.0)),
    )
    return fx.Scene(sims, [splash, rain], fps=fps)


def build_view(params: RainParams, scene: fx.Scene):
    import render  # here, not at the top: simulating a preset never loads the renderer

    pools, energy = scene.pools(), params.look.energy
    layers = [
        # lit, not glowing: the far drops and splashes send less light (no bright band at the horizon)
        render.Streaks(
            pools["drops"], color=render.PER_PARTICLE, energy=energy, radius=0.008, shutter=1.0, falloff=FALLOFF
        ),
        render.Points(pools["splashes"], color=render.PER_PARTICLE, energy=0.5 * energy, radius=0.01, falloff=FALLOFF),
    ]
    look = params.look
    if look.ground != "off":
        # dark asphalt under a night sky: what it shows is mostly the light it reflects
        ground = render.Floor(
            color=(0.05, 0.055, 0.065),
            pattern="plain",
            grain=0.5,
            light=(0.2, 1.0, -0.3),
            key=0.25,
            ambient=0.6,
            fade=28.0,
            wet=look.wetness if look.ground == "wet" else 0.0,
            puddles=look.puddles,
            puddle_size=2.5,
            reflections=look.ground == "wet",
        )
        layers.insert(0, ground)
    camera = render.Camera(eye=(0.0, 2.2, 9.0), target=(0.0, 0.9, -4.0), fov=62.0)
    look = render.Look(
        background_top=(0.008, 0.01, 0.018),
        background_bottom=(0.07, 0.075, 0.095),
        bloom=0.25,
        bloom_threshold=0.6,
        exposure=params.look.exposure,
    )
    return render.View(layers, camera, look)


PRESET = fx.Preset(
    name="rain",
    summary="streaking drops at terminal velocity in gusting wind, splashing on the ground",
    params=RainParams,
    scene=build_scene,
    view=build_view,
    frames=90,
    accuracy=ACCURACY,
    bench=fx.BenchSample({"drops.rate": 300.0}),
    regression=fx.Regression(
        {"drops.rate": 200.0}, frames=(20, 50), pos_atol=1e-4, vel_atol=1e-4, resume_at=38, fps_pos_atol=3e-2
    ),
    pools=("drops", "splashes"),
    emitters=("splashes", "drops"),
    looks={"ground": {"look.ground": "off"}, "wet reflections": {"look.ground": "dry"}},
)
