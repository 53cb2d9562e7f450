"""Rain: drops falling at terminal velocity under gusting wind, drawn as motion-blur streaks, that
splash where they hit the ground (a sub-emitter on collision), in a cool palette with depth.

A drop is pulled toward the air's velocity: a = g + k (w(t) - v). Its terminal velocity is
w + g / k, so k = g / fall_speed gives the wanted fall speed and the drops lean with the wind.
Gravity plus this linear pull is exactly what the Exponential integrator solves at any step.
"""

import numpy as np

import fx
import render
from fx.emitters import Emitter, Flight
from fx.params import Params, field
from effects._common import choice as _choice

G = 9.81


class DropParams(Params):
    rate: float = field(1400.0, "drops per second over the whole area", "1/s", ge=0.0, le=50000.0)
    fall_speed: float = field(9.0, "terminal fall speed in still air", "m/s", ge=1.0, le=30.0)
    area: float = field(26.0, "depth of the rain area (its width is 1.3 times that)", "m", gt=1.0, le=200.0)


class WindParams(Params):
    speed: float = field(3.0, "mean wind speed along +x", "m/s", ge=-30.0, le=30.0)
    gust: float = field(0.5, "gust strength (fraction of the wind speed)", "", ge=0.0, le=2.0)
    gust_frequency: float = field(0.3, "gust frequency", "Hz", gt=0.0, le=5.0)


class SplashParams(Params):
    count: int = field(4, "droplets per splash", "", ge=0, le=20)
    speed: float = field(1.6, "droplet launch speed", "m/s", ge=0.0, le=10.0)


class RainLookParams(Params):
    exposure: float = field(1.0, "exposure multiplier", "", gt=0.0, le=20.0)
    energy: float = field(1.4, "light per drop", "", ge=0.0, le=100.0)


class RainParams(Params):
    """Parameters of the rain preset."""

    drops: DropParams = DropParams()
    wind: WindParams = WindParams()
    splash: SplashParams = SplashParams()
    look: RainLookParams = RainLookParams()


DEFAULT_FRAMES = 90
HEIGHT = 12.0  # m: drops are born this high, already at their terminal speed
FALLOFF = 7.0  # m from the camera: beyond it drops and splashes dim as (FALLOFF / depth)^2
# Accuracy at frame rate (fx bench): TOLERANCE_M is the largest position error accepted for any
# drop or droplet at a frame time (0.25 px at the default camera, 4 cm a pixel); INTEGRATOR and
# SUBSTEPS are the cheapest choice that meets it, and the test suite checks they still are.
TOLERANCE_M = 0.01
INTEGRATOR, SUBSTEPS = "exponential", "auto"


def build(params: RainParams, seed: int = 0, fps: float = 30.0, integrator=None) -> render.Scene:
    dt = 1.0 / fps
    d, w, sp = params.drops, params.wind, params.splash
    rate = G / d.fall_speed
    fall_time = HEIGHT / d.fall_speed
    capacity = int(d.rate * (fall_time + 0.5)) + 256
    drops = fx.Particles(capacity, columns=["tint", "color"], name="drops")
    splashes = fx.Particles(max(64, int(d.rate * sp.count * 0.5)), columns=["tint", "color"], name="splashes")
    wind = fx.Wind((w.speed, 0.0, 0.0), coupling=rate, gust=w.gust, gust_frequency=w.gust_frequency)
    sims = [fx.Simulation(drops, forces=[fx.Gravity((0, -G, 0)), wind], dt=dt, **_choice(integrator, INTEGRATOR, SUBSTEPS)),
            fx.Simulation(splashes, forces=[fx.Gravity((0, -G, 0))], dt=dt, **_choice(integrator, INTEGRATOR, SUBSTEPS))]
    cool = ((0.55, 0.65, 0.85), (0.45, 0.55, 0.8), (0.7, 0.78, 0.95))
    drop_emitter = Emitter(drops, key=1, seed=seed, rate=d.rate, shape="box",
                           center=(0.0, HEIGHT, -d.area / 2 + 6.0), size=(d.area * 1.3, 0.5, d.area),
                           direction=(0, -1, 0), speed=(d.fall_speed, d.fall_speed), life=(3 * fall_time, 3 * fall_time),
                           tints=cool, flight=Flight((0.0, -G, 0.0), rate, (w.speed, 0.0, 0.0)))
    splash_emitter = Emitter(splashes, key=2, seed=seed, direction=(0, 1, 0), spread=60.0,
                             speed=(0.5 * sp.speed, sp.speed), life=(0.18, 0.35), tints=((0.8, 0.85, 1.0),),
                             flight=Flight((0.0, -G, 0.0)))

    def after_frame(scene):
        state = drops.state()
        landed = state["pos"][:, 1] <= 0.0
        if landed.any():
            pos, vel = state["pos"][landed], state["vel"][landed]
            since = np.clip(pos[:, 1] / np.minimum(vel[:, 1], -1e-6), 0.0, dt)  # when each crossed y = 0
            order = np.argsort(-since, kind="stable")  # splash in landing order: the same at any frame rate
            pos, vel, since = pos[order], vel[order], since[order]
            where = (pos - vel * since[:, None]) * [1, 0, 1]
            drops.retire(state["id"][landed])
            if sp.count:
                splash_emitter.spawn(len(where) * sp.count, origin=np.repeat(where, sp.count, axis=0),
                                     since=np.repeat(since, sp.count))
        # drops are born moving with the mean air so they fall straight into their lean
        drop_emitter.emit(scene.time - dt, dt, velocity=(w.speed, 0.0, 0.0))

    layers = [
        # lit, not glowing: the far drops and splashes send less light (no bright band at the horizon)
        render.Layer(drops, "streaks", color="column", energy=params.look.energy, size=0.008, shutter=1.0, falloff=FALLOFF),
        render.Layer(splashes, "points", color="column", energy=0.5 * params.look.energy, size=0.01, falloff=FALLOFF),
    ]
    camera = render.Camera(eye=(0.0, 2.2, 9.0), target=(0.0, 0.9, -4.0), fov=62.0)
    look = render.Look(background=((0.035, 0.04, 0.055), (0.008, 0.01, 0.018)), bloom=0.25,
                       bloom_threshold=0.6, exposure=params.look.exposure)
    scene = render.Scene(sims, layers, camera, look, fps=fps, after_frame=[after_frame])
    scene.emitters = [drop_emitter, splash_emitter]
    scene.drops, scene.splashes = drops, splashes
    return scene
