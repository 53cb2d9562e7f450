"""Confetti: two cannons fire bursts of rectangular flakes that tumble, flutter and settle.

Flakes are thin plates with real rotation (fx.Rotation: Euler's equations with thin-plate
inertia) and orientation-dependent drag (fx.PlateDrag: strong face-on, weak edge-on), so they
flutter and drift as they fall. They land on a penalty floor with friction and, once down, a
spin-damping torque stops them: they come to rest. Drawn as opaque two-sided quads that flicker
as they turn, in a bright palette.
"""

import numpy as np
import taichi as ti

import fx
import render
from fx.emitters import Burst, Emitter, Flight
from fx.params import Params, field
from fx.rng import uniform_np
from effects._common import simulation as _simulation

PALETTE = ((0.9, 0.08, 0.1), (1.0, 0.75, 0.05), (0.1, 0.35, 0.95), (0.1, 0.75, 0.3), (0.95, 0.3, 0.65),
           (0.95, 0.95, 0.95), (0.55, 0.15, 0.8))


class CannonParams(Params):
    count: int = field(450, "flakes per shot", "", ge=1, le=20000)
    shots: int = field(2, "shots per cannon", "", ge=1, le=20)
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


class ConfettiParams(Params):
    """Parameters of the confetti preset."""

    cannon: CannonParams = CannonParams()
    flake: FlakeParams = FlakeParams()


DEFAULT_FRAMES = 150
FLOOR_HEIGHT = 0.0
# Accuracy at frame rate (fx bench): TOLERANCE_M is the largest position error accepted for any
# flake at a frame time (0.25 px at the default camera, 1.6 cm a pixel); INTEGRATOR and SUBSTEPS
# are the cheapest choice that meets it, and the test suite checks they still are.
TOLERANCE_M = 0.004
INTEGRATOR, SUBSTEPS = "symplectic_euler", 48


@ti.data_oriented
class GroundSpinDamping:
    """A torque that stops a flake's spin once it lies on the floor: tau = -c w below `height` m."""

    def __init__(self, c, height):
        self.c, self.height = float(c), float(height)

    @ti.func
    def torque(self, i, q, w, x, v, t):
        tau = ti.Vector([0.0, 0.0, 0.0])
        if x[1] < self.height:
            tau = -self.c * w
        return tau


def build(params: ConfettiParams, seed: int = 0, fps: float = 30.0, integrator=None) -> render.Scene:
    dt = 1.0 / fps
    c, f = params.cannon, params.flake
    total = 2 * c.count * c.shots
    flakes = fx.Particles(total + 16, columns=["orientation", "angvel", "tint", "color"], name="flakes")
    inertia = fx.thin_plate(f.width, f.height)
    plate_i = f.mass * min(inertia)
    floor = fx.PlaneWall(point=(0.0, FLOOR_HEIGHT, 0.0), normal=(0, 1, 0), stiffness=40.0 * f.mass / 2e-4,
                         damping=2.0 * (40.0 * f.mass / 2e-4 * f.mass) ** 0.5, friction=20.0 * f.mass)
    rotation = fx.Rotation(inertia, [fx.AngularDrag(0.05 * plate_i), GroundSpinDamping(60.0 * plate_i, 0.02)])
    sim = _simulation(flakes, [fx.Gravity(), fx.PlateDrag(flakes, f.drag_face, f.drag_edge), floor], dt, integrator,
                      INTEGRATOR, SUBSTEPS, rotation=rotation)
    # from birth to the frame's end a flake flies under gravity and the plate drag averaged over
    # orientations, (c_n + 2 c_t) / 3 (the tumble's lift is left out for that fraction of a frame)
    flight = Flight((0.0, -9.81, 0.0), (f.drag_face + 2.0 * f.drag_edge) / 3.0 / f.mass)
    cannons = []
    for key, (x, direction) in enumerate(((-2.6, (0.42, 1.0, -0.1)), (2.6, (-0.42, 1.0, -0.1))), start=1):
        cannons.append(Emitter(
            flakes, key=key, seed=seed, shape="disk", center=(x, 0.1, 0.0), radius=0.08, axis=direction,
            bursts=[Burst(time=0.05 + 0.15 * (key - 1), count=c.count, cycles=c.shots, interval=c.interval)],
            direction=direction, spread=c.spread, speed=(0.7 * c.speed, c.speed), life=(1e9, 1e9),
            tints=PALETTE, mass=f.mass, flight=flight))

    def after_frame(scene):
        for cannon in cannons:
            ids = cannon.emit(scene.time - dt, dt)
            if len(ids):
                _tumble(flakes, ids, cannon.seed, f.spin)
        _shade_colour(flakes)

    layers = [render.Layer(flakes, "quads", half_size=(f.width / 2, f.height / 2), light=(0.3, 1.0, 0.6),
                           ambient=0.35, energy=1.0)]
    camera = render.Camera(eye=(0.0, 1.5, 5.0), target=(0.0, 1.4, 0.0), fov=62.0)
    look = render.Look(background=((0.22, 0.2, 0.19), (0.045, 0.05, 0.07)), tonemap="aces", exposure=1.1)
    scene = render.Scene([sim], layers, camera, look, fps=fps, after_frame=[after_frame])
    scene.emitters = cannons
    scene.flakes = flakes
    return scene


def _tumble(pool, ids, seed, spin):
    """Random orientations (uniform quaternions, Shoemake) and spins for freshly fired flakes."""
    slots = pool.slots_of(ids)
    u = [uniform_np(seed, ids, 70 + k) for k in range(3)]
    a, b = np.sqrt(1 - u[0]), np.sqrt(u[0])
    quats = np.stack([a * np.sin(2 * np.pi * u[1]), a * np.cos(2 * np.pi * u[1]),
                      b * np.sin(2 * np.pi * u[2]), b * np.cos(2 * np.pi * u[2])], axis=1)
    axis = np.stack([uniform_np(seed, ids, 80 + k) - 0.5 for k in range(3)], axis=1)
    axis /= np.maximum(np.linalg.norm(axis, axis=1, keepdims=True), 1e-9)
    spins = axis * spin * (0.5 + uniform_np(seed, ids, 90))[:, None]
    # born `age` s before now: turn each flake on by its free spin since (q exp(w t / 2), body frame)
    age = pool.core_arrays()["age"][slots].astype(float)
    quats = _quat_mul(quats, _quat_exp(spins * age[:, None]))
    orientation = pool.extra["orientation"].to_numpy()
    angvel = pool.extra["angvel"].to_numpy()
    orientation[slots], angvel[slots] = quats, spins
    pool.extra["orientation"].from_numpy(orientation)
    pool.extra["angvel"].from_numpy(angvel)


def _quat_mul(a, b):
    """Hamilton products of rows of quaternions (w, x, y, z)."""
    aw, ax, ay, az = a.T
    bw, bx, by, bz = b.T
    return np.stack([aw * bw - ax * bx - ay * by - az * bz, aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw], axis=1)


def _quat_exp(r):
    """Rows of rotations by |r| radians about r / |r|, as unit quaternions."""
    angle = np.linalg.norm(r, axis=1, keepdims=True)
    scale = np.where(angle > 1e-9, np.sin(0.5 * angle) / np.maximum(angle, 1e-300), 0.5)
    return np.concatenate([np.cos(0.5 * angle), scale * r], axis=1)


def _shade_colour(pool):
    """The quads take their colour straight from the tint (the renderer shades by orientation)."""
    pool.extra["color"].copy_from(pool.extra["tint"])
