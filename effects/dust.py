"""Dust: motes drifting in a slow curl-noise flow inside a shaft of light.

Each mote is dragged toward a divergence-free curl-noise air velocity, a = k (u(x, t) - v), so
motes swirl without bunching up; symplectic Euler at two substeps a frame is the cheapest
integrator that keeps them within the preset's tolerance of the exact paths (`fx bench`). Motes
fade in and out over their lives and are lit by where they are in the beam: brightness
exp(-d^2 / (2 w^2)) of their distance d to the beam's axis. They are drawn as soft translucent
sprites, composited order-independently, that thin out where they meet the floor (soft particles)
and blur into discs out of the lens's focus (depth of field).

The shaft itself is the light the beam's air scatters towards the camera (render.LightShaft:
single scattering, closed form along each pixel's ray, brighter looking into the light), and it
lights a patch of the wooden floor where it lands.
"""

from typing import Literal

import fx
from fx.emitters import Birth, Burst, Emitter, Shape, Velocity
from fx.looks import BeamLight, LifeLook
from fx.params import Params, field

VOLUME = (6.0, 4.0, 6.5)  # m: the room's air the motes live in, centred at VOLUME_CENTRE (up to 2 m from the lens)
VOLUME_CENTRE = (0.0, 2.0, 1.0)
EYE = (0.0, 1.9, 6.5)
BEAM_FROM, BEAM_TO = (-2.2, 4.4, -1.0), (1.4, 0.0, 0.6)  # a shaft from a high window to the floor
WARM_WHITES = ((1.0, 0.92, 0.78), (0.95, 0.9, 0.85), (1.0, 0.85, 0.7))


class MoteParams(Params):
    count: int = field(1200, "motes in the air at a time", "", ge=1, le=100000, layout=True)
    life: float = field(8.0, "mean mote life", "s", ge=0.5, le=60.0)
    size: float = field(0.018, "mote radius", "m", ge=0.001, le=0.2)
    alpha: float = field(0.55, "peak opacity of a mote", "", ge=0.0, le=1.0)
    soft: float = field(
        0.15, "motes fade out over this distance in front of the floor (soft particles)", "m", ge=0.0, le=5.0
    )


class FlowParams(Params):
    speed: float = field(0.12, "RMS speed of the air", "m/s", ge=0.0, le=5.0)
    scale: float = field(1.6, "eddy size", "m", gt=0.05, le=50.0)
    coupling: float = field(1.5, "how fast motes pick up the air's velocity", "1/s", gt=0.0, le=50.0)
    evolution: float = field(0.25, "how fast the eddies change", "rad/s", ge=0.0, le=10.0)


class BeamParams(Params):
    width: float = field(0.6, "beam half-width (gaussian sigma)", "m", gt=0.01, le=10.0)
    brightness: float = field(1.4, "light on a mote at the beam's centre", "", ge=0.0, le=50.0)
    ambient: float = field(0.12, "light on a mote outside the beam", "", ge=0.0, le=10.0)
    shaft: Literal["on", "off"] = field("on", "the visible shaft of light (scattering in the air)", "", layout=True)
    haze: float = field(0.5, "scattering of the air in the beam: the visible shaft (0: none)", "1/m", ge=0.0, le=20.0)
    forward: float = field(0.45, "forward scattering of the dust (Henyey-Greenstein g)", "", ge=-0.9, le=0.9)
    pool: float = field(5.0, "brightness of the patch the beam lights on the floor", "", ge=0.0, le=100.0)


class RoomParams(Params):
    floor: Literal["on", "off"] = field("on", "a wooden floor under the motes", "", layout=True)
    pattern: Literal["boards", "tiles", "grid", "plain"] = field("boards", "the floor's pattern", "")
    light: float = field(0.12, "the room's dim light on the floor", "", ge=0.0, le=10.0)


class LensParams(Params):
    aperture: float = field(0.08, "lens diameter: depth of field on the near motes (0: all sharp)", "m", ge=0.0, le=1.0)
    focus: float = field(6.8, "distance in focus (the shaft)", "m", gt=0.1, le=100.0)
    floor: Literal["sharp", "blurred"] = field(
        "sharp", "the floor through the lens too (blurred: a gather, a few ms a frame)", "", layout=True
    )


class DustParams(Params):
    """Parameters of the dust preset."""

    motes: MoteParams = MoteParams()
    flow: FlowParams = FlowParams()
    beam: BeamParams = BeamParams()
    room: RoomParams = RoomParams()
    lens: LensParams = LensParams()


# the largest position error accepted for any mote at a frame time: 0.12 px at the default camera
ACCURACY = fx.Accuracy(tolerance_m=0.002, integrator="symplectic_euler", substeps=2)


def build_scene(params: DustParams, seed: int = 0, fps: float = 30.0, integrator=None) -> fx.Scene:
    m, f, b = params.motes, params.flow, params.beam
    motes = fx.Particles(int(m.count * 1.3) + 32, columns=["tint", "color"], name="motes")
    noise = fx.CurlNoise(amplitude=f.speed, scale=f.scale, coupling=f.coupling, evolution=f.evolution, seed=seed)
    sim = ACCURACY.simulation(motes, [noise, fx.Gravity((0.0, -0.004, 0.0))], 1.0 / fps, integrator)
    emitter = Emitter(
        motes,
        "motes",
        key=1,
        seed=seed,
        rate=m.count / m.life,
        shape=Shape.box(VOLUME_CENTRE, VOLUME),
        bursts=[Burst(time=0.0, count=int(0.8 * m.count))],  # the room starts full of dust
        velocity=Velocity(spread=180.0, speed=(0.0, 0.05)),
        birth=Birth(life=(0.6 * m.life, 1.4 * m.life), mass=1e-6, tints=WARM_WHITES),
    )
    fade = LifeLook(motes, ((0.0, 0.0), (0.15, 1.0), (0.8, 1.0), (1.0, 0.0)))
    beam = BeamLight(motes, BEAM_FROM, BEAM_TO, b.width, b.brightness, b.ambient)
    return fx.Scene([sim], [emitter], after_frame=[fade, beam], fps=fps)


def build_view(params: DustParams, scene: fx.Scene):
    import render  # here, not at the top: simulating a preset never loads the renderer

    m, b, room, lens = params.motes, params.beam, params.room, params.lens
    floor = render.Floor(
        color=(0.16, 0.11, 0.07),
        pattern=room.pattern,
        spacing=0.18,
        contrast=0.35,
        line=0.006,
        grain=0.25,
        light=(0.3, 1.0, 0.2),
        key=room.light,
        ambient=0.3,
        fade=14.0,
    )
    layers = [floor] if room.floor == "on" else []
    layers.append(
        render.Sprites(scene.pools()["motes"], color=render.PER_PARTICLE, alpha=m.alpha, radius=m.size, soft=m.soft)
    )
    if b.shaft == "on":
        shaft = render.LightShaft(
            BEAM_FROM,
            BEAM_TO,
            width=0.75 * b.width,
            color=WARM_WHITES[0],
            density=b.haze,
            anisotropy=b.forward,
            pool=b.pool,
        )
        layers.append(shaft)
    camera = render.Camera(
        eye=EYE,
        target=(0.0, 1.9, 0.0),
        fov=52.0,
        aperture=lens.aperture,
        focus=lens.focus,
        blur_surfaces=lens.floor == "blurred",
    )
    look = render.Look(
        background_top=(0.03, 0.025, 0.02), background_bottom=(0.012, 0.01, 0.008), bloom=0.3, bloom_threshold=0.8
    )
    return render.View(layers, camera, look)


PRESET = fx.Preset(
    name="dust",
    summary="motes drifting in slow curl-noise air through a shaft of light",
    params=DustParams,
    scene=build_scene,
    view=build_view,
    frames=120,
    accuracy=ACCURACY,
    bench=fx.BenchSample({"motes.count": 300}),
    regression=fx.Regression(
        {"motes.count": 150}, frames=(20, 45), pos_atol=1e-4, vel_atol=1e-4, resume_at=20, fps_pos_atol=1e-2
    ),
    pools=("motes",),
    emitters=("motes",),
    looks={
        "floor": {"off": {"room.floor": "off"}},
        "light shaft": {"off": {"beam.shaft": "off"}},
        "depth of field": {"off": {"lens.aperture": 0.0}},
        "lens on the floor": {"on": {"lens.floor": "blurred"}},
        "soft particles": {"off": {"motes.soft": 0.0}},
    },
)
