"""Confetti: two cannons fire bursts of rectangular flakes that tumble, flutter and settle.

Flakes are thin plates with real rotation (fx.Rotation: Euler's equations with thin-plate
inertia) and orientation-dependent drag (fx.PlateDrag: strong face-on, weak edge-on), so they
flutter and drift as they fall. They land on a penalty floor with friction and, once down, a
spin-damping torque stops them: they come to rest. Drawn as opaque two-sided quads that flicker
as they turn, in a bright palette: the printed face brighter than the back, with a white glint as
a flake turns through the mirror angle of the key light. They fall onto a wooden floor that takes
their soft shadows (sharp under a landed flake, wide and faint under one high up) and where the
landed flakes pile into a carpet under the cannons' arcs.
"""

from typing import Literal

import fx
from fx.emitters import Birth, Burst, Emitter, Flight, Shape, Velocity
from fx.params import Params, field

PALETTE = (
    (0.9, 0.08, 0.1),
    (1.0, 0.75, 0.05),
    (0.1, 0.35, 0.95),
    (0.1, 0.75, 0.3),
    (0.95, 0.3, 0.65),
    (0.95, 0.95, 0.95),
    (0.55, 0.15, 0.8),
)
FLOOR_HEIGHT = 0.0
CANNONS = ((-2.6, (0.42, 1.0, -0.1)), (2.6, (-0.42, 1.0, -0.1)))  # (x in m, muzzle direction)


class CannonParams(Params):
    count: int = field(450, "flakes per shot", "", ge=1, le=20000, layout=True)
    shots: int = field(2, "shots per cannon", "", ge=1, le=20, layout=True)
    interval: float = field(1.1, "time between shots", "s", gt=0.05, le=10.0)
    speed: float = field(13.0, "muzzle speed", "m/s", ge=0.5, le=40.0)
    spread: float = field(14.0, "muzzle cone half-angle", "deg", ge=0.0, le=90.0)


class FlakeParams(Params):
    width: float = field(0.05, "flake width", "m", ge=0.002, le=0.5)
    height: float = field(0.032, "flake height", "m", ge=0.002, le=0.5)
    mass: float = field(2e-4, "flake mass", "kg", ge=1e-6, le=0.1)
    drag_face: float = field(1.2e-3, "drag when falling face-on", "kg/s", ge=0.0, le=1.0)
    drag_edge: float = field(1e-4, "drag when slicing edge-on", "kg/s", ge=0.0, le=1.0)
    spin: float = field(14.0, "initial spin", "rad/s", ge=0.0, le=200.0)


class ConfettiLookParams(Params):
    sheen: float = field(0.5, "white glint of a flake turning through the light's mirror angle", "", ge=0.0, le=10.0)
    back: float = field(0.7, "brightness of a flake's back relative to its printed face", "", ge=0.0, le=1.0)
    floor: Literal["on", "off"] = field("on", "a wooden floor under the flakes", "", layout=True)
    pattern: Literal["boards", "tiles", "grid", "plain"] = field("boards", "the floor's pattern", "")
    shadows: Literal["on", "off"] = field("on", "the flakes' soft shadows on the floor", "", layout=True)
    shadow: float = field(1.0, "strength of the flakes' shadows", "", ge=0.0, le=5.0)


class ConfettiParams(Params):
    """Parameters of the confetti preset."""

    cannon: CannonParams = CannonParams()
    flake: FlakeParams = FlakeParams()
    look: ConfettiLookParams = ConfettiLookParams()


# the largest position error accepted for any flake at a frame time: 0.25 px at the default camera
ACCURACY = fx.Accuracy(tolerance_m=0.004, integrator="symplectic_euler", substeps=48)


def _simulation(flakes, f: FlakeParams, dt: float, integrator):
    inertia = fx.thin_plate(f.width, f.height)
    plate_i = f.mass * min(inertia)
    stiffness = 40.0 * f.mass / 2e-4  # N/m: the floor gives as much under any flake mass
    floor = fx.PlaneWall(
        point=(0.0, FLOOR_HEIGHT, 0.0),
        normal=(0, 1, 0),
        stiffness=stiffness,
        damping=2.0 * (stiffness * f.mass) ** 0.5,
        friction=20.0 * f.mass,
    )
    rotation = fx.Rotation(inertia, [fx.AngularDrag(0.05 * plate_i), fx.SpinDampingBelow(60.0 * plate_i, 0.02)])
    forces = [fx.Gravity(), fx.PlateDrag(flakes, f.drag_face, f.drag_edge), floor]
    return ACCURACY.simulation(flakes, forces, dt, integrator, rotation=rotation)


def build_scene(params: ConfettiParams, seed: int = 0, fps: float = 30.0, integrator=None) -> fx.Scene:
    c, f = params.cannon, params.flake
    flakes = fx.Particles(2 * c.count * c.shots + 16, columns=["orientation", "angvel", "tint", "color"], name="flakes")
    # from birth to the frame's end a flake flies under gravity and the plate drag averaged over
    # orientations, (c_n + 2 c_t) / 3 (the tumble's lift is left out for that fraction of a frame)
    flight = Flight((0.0, -9.81, 0.0), (f.drag_face + 2.0 * f.drag_edge) / 3.0 / f.mass)
    cannons = [
        Emitter(
            flakes,
            f"cannon{key}",
            key=key,
            seed=seed,
            shape=Shape.disk((x, 0.1, 0.0), 0.08, direction),
            bursts=[Burst(time=0.05 + 0.15 * (key - 1), count=c.count, cycles=c.shots, interval=c.interval)],
            velocity=Velocity(direction, c.spread, (0.7 * c.speed, c.speed)),
            birth=Birth(life=(1e9, 1e9), mass=f.mass, tints=PALETTE, tumble=f.spin),
            flight=flight,
        )
        for key, (x, direction) in enumerate(CANNONS, start=1)
    ]
    return fx.Scene([_simulation(flakes, f, 1.0 / fps, integrator)], cannons, fps=fps)


def build_view(params: ConfettiParams, scene: fx.Scene):
    import render  # here, not at the top: simulating a preset never loads the renderer

    f, look = params.flake, params.look
    flakes = scene.pools()["flakes"]
    light = (0.3, 1.0, 0.6)
    layers = [
        render.Quads(flakes, extent=(f.width, f.height), light=light, ambient=0.35, sheen=look.sheen, back=look.back)
    ]
    if look.floor == "on":
        floor = render.Floor(
            height=FLOOR_HEIGHT,
            color=(0.15, 0.09, 0.055),
            pattern=look.pattern,
            spacing=0.2,
            contrast=0.3,
            line=0.005,
            grain=0.1,
            light=light,
            ambient=0.45,
            fade=30.0,
            shadow_pool=flakes if look.shadows == "on" else None,
            shadow_radius=(f.width * f.height / 3.14159) ** 0.5,
            shadow=look.shadow,
            softness=0.03,
        )
        layers.insert(0, floor)
    camera = render.Camera(eye=(0.0, 1.6, 5.2), target=(0.0, 1.1, 0.0), fov=62.0)
    look = render.Look(
        background_top=(0.03, 0.035, 0.05), background_bottom=(0.1, 0.09, 0.09), tonemap="aces", exposure=1.1
    )
    return render.View(layers, camera, look)


PRESET = fx.Preset(
    name="confetti",
    summary="cannon bursts of tumbling, fluttering flakes that settle on the floor",
    params=ConfettiParams,
    scene=build_scene,
    view=build_view,
    frames=150,
    accuracy=ACCURACY,
    bench=fx.BenchSample({"cannon.count": 60, "cannon.shots": 1}, warm_frames=20, horizon=15),
    regression=fx.Regression(
        {"cannon.count": 40, "cannon.shots": 1},
        frames=(20, 45),
        pos_atol=1e-4,
        vel_atol=5e-4,
        resume_at=15,
        fps_pos_atol=None,
        fps_exempt="its flakes tumble chaotically (torque-free precession about a plate's middle "
        "axis is unstable) and fly their first fraction of a frame without the tumble, "
        "so 30 and 60 fps part by about 0.3 m after 1 s",
    ),
    pools=("flakes",),
    emitters=("cannon1", "cannon2"),
    looks={
        "floor": {"off": {"look.floor": "off"}},
        "shadows": {"off": {"look.shadows": "off"}},
        "sheen": {"off": {"look.sheen": 0.0}},
    },
)
