"""Hair: strands pinned to a head that sways and turns, with stretch and bend springs, collision
with the head, and anti-aliased strands shaded from root to tip.

Each strand is a chain of particles: stretch springs join neighbours, softer bend springs join
every second node. Roots are pinned (inverse mass 0) and moved kinematically with the head:
each frame they get the velocity that carries them to the head's new pose, so the integrator
moves them there exactly. The head is a penalty sphere whose centre follows the sway. The scene
uses symplectic Euler at 96 substeps a frame (more if the parameters need them for stability):
the cheapest choice that meets TOLERANCE_M in `fx bench`.
"""

import math

import numpy as np
import taichi as ti

import fx
import render
from fx.emitters import cone_directions
from fx.forces.base import Force, Rates, max_inv_mass
from fx.params import Params, field
from effects._common import simulation as _simulation


class StrandParams(Params):
    count: int = field(240, "strands", "", ge=1, le=20000)
    nodes: int = field(14, "particles per strand", "", ge=3, le=128)
    length: float = field(0.26, "strand length", "m", gt=0.01, le=3.0)
    stiffness: float = field(25.0, "stretch spring stiffness", "N/m", gt=0.0, le=1e5)
    bend: float = field(2.0, "bend spring stiffness", "N/m", ge=0.0, le=1e5)
    damping: float = field(6e-4, "spring dashpot", "kg/s", ge=0.0, le=10.0)
    node_mass: float = field(1e-5, "mass of each particle", "kg", ge=1e-8, le=1.0)


class HeadParams(Params):
    radius: float = field(0.11, "head radius", "m", gt=0.01, le=2.0)
    sway: float = field(0.12, "side-to-side sway amplitude", "m", ge=0.0, le=2.0)
    sway_frequency: float = field(0.45, "sway frequency", "Hz", ge=0.0, le=5.0)
    turn: float = field(35.0, "turn amplitude about the vertical", "deg", ge=0.0, le=180.0)
    turn_frequency: float = field(0.3, "turn frequency", "Hz", ge=0.0, le=5.0)


class HairParams(Params):
    """Parameters of the hair preset."""

    strands: StrandParams = StrandParams()
    head: HeadParams = HeadParams()


DEFAULT_FRAMES = 120
CENTRE = np.array([0.0, 1.6, 0.0])
PREROLL = 1.5  # s of simulation before the first frame
# The head's penalty stiffness relative to the stretch springs: a collider stiffer than the strands
# drags draped strands along as the head sways and stretches them (29 % at 4x); at 0.4x they slide.
COLLIDER_STIFFNESS = 0.4
# Accuracy at frame rate (fx bench): TOLERANCE_M is the largest position error accepted for any
# strand node at a frame time (2.5 px at the default camera, 2 mm a pixel: strands sliding over the
# penalty head converge unevenly, and float32 rounding in the stiff springs alone leaves ~1 mm over
# 0.5 s); INTEGRATOR and SUBSTEPS are the cheapest choice that meets it, and the test suite checks
# they still are.
TOLERANCE_M = 5e-3
INTEGRATOR, SUBSTEPS = "symplectic_euler", 96


@ti.data_oriented
class HeadCollider(Force):
    """A penalty sphere that moves: f = (-k d - c v_rel . n) n while d = |x - c(t)| - R < 0 [N],
    c(t) = c0 + (t - t0) u: the centre at the frame's start and its velocity are set every frame
    (fields, so the kernel is not rebuilt), and the sphere moves smoothly through the substeps.
    A centre held for a whole frame jumped 5 mm into draped strands at each frame and stretched
    them by 4 %."""

    def __init__(self, radius, stiffness, damping):
        self.radius, self.k, self.c = float(radius), float(stiffness), float(damping)
        self.centre = ti.Vector.field(3, fx.runtime.real(), ())
        self.velocity = ti.Vector.field(3, fx.runtime.real(), ())
        self.start = ti.field(fx.runtime.real(), ())

    def __repr__(self):
        return f"HeadCollider(radius={self.radius}, stiffness={self.k}, damping={self.c})"

    @ti.func
    def force(self, i, x, v, t):
        r = x - (self.centre[None] + (t - self.start[None]) * self.velocity[None])
        dist = r.norm()
        f = ti.Vector([0.0, 0.0, 0.0])
        if dist < self.radius and dist > 1e-9:
            n = r / dist
            rel = v - self.velocity[None]
            f = (-self.k * (dist - self.radius) - self.c * rel.dot(n)) * n
        return f

    def rates(self, particles) -> Rates:
        inv_m = max_inv_mass(particles)
        return Rates(omega=math.sqrt(self.k * inv_m), gamma=self.c * inv_m)


def head_pose(head: HeadParams, t: float):
    """(centre, yaw) of the head at time t."""
    centre = CENTRE + [head.sway * math.sin(2 * math.pi * head.sway_frequency * t), 0.0, 0.0]
    yaw = math.radians(head.turn) * math.sin(2 * math.pi * head.turn_frequency * t)
    return centre, yaw


def _yaw(directions, angle):
    c, s = math.cos(angle), math.sin(angle)
    rot = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return directions @ rot.T


def build(params: HairParams, seed: int = 0, fps: float = 30.0, integrator=None) -> render.Scene:
    dt = 1.0 / fps
    st, head = params.strands, params.head
    n, nodes = st.count, st.nodes
    rest = st.length / (nodes - 1)
    # roots on the top and back of the scalp, uniform on a cap
    scalp = cone_directions((0.0, 0.55, -0.83), 62.0, seed, np.arange(n), stream=1)
    centre0, yaw0 = head_pose(head, 0.0)
    roots = centre0 + head.radius * _yaw(scalp, yaw0)
    k = np.arange(nodes)
    # strands start straight out from the scalp (clear of the head), then a pre-roll lets them drape
    pos = roots[:, None, :] + k[None, :, None] * rest * _yaw(scalp, yaw0)[:, None, :]
    hair = fx.Particles(n * nodes, name="hair")
    pinned = np.tile(k == 0, n)
    hair.add(pos=pos.reshape(-1, 3), mass=st.node_mass, pinned=pinned)
    base = (np.arange(n) * nodes)[:, None]
    stretch = fx.Springs(np.stack([base + k[:-1], base + k[1:]], -1).reshape(-1, 2), rest=rest, ks=st.stiffness,
                         kd=st.damping)
    forces = [fx.Gravity(), stretch, fx.Drag(4.0 * st.node_mass)]  # air drag: strands settle in ~0.3 s
    if st.bend > 0:
        forces.append(fx.Springs(np.stack([base + k[:-2], base + k[2:]], -1).reshape(-1, 2), rest=2 * rest,
                                 ks=st.bend, kd=0.5 * st.damping))
    collider = HeadCollider(head.radius + 0.006, stiffness=COLLIDER_STIFFNESS * st.stiffness, damping=0.5 * st.damping)
    collider.centre[None] = centre0.tolist()
    forces.append(collider)
    sim = _simulation(hair, forces, dt, integrator, INTEGRATOR, SUBSTEPS)
    root_slots = np.arange(n) * nodes
    sim.run(int(round(PREROLL * fps)))  # settle under gravity with the head still: frame 0 shows draped hair

    def before_frame(scene):
        t0, t1 = scene.time, scene.time + dt
        (c0, yaw0), (c1, yaw1) = head_pose(head, t0), head_pose(head, t1)
        start, end = c0 + head.radius * _yaw(scalp, yaw0), c1 + head.radius * _yaw(scalp, yaw1)
        hair.update(root_slots, pos=start, vel=(end - start) / dt)  # pinned: they move with their velocity
        collider.centre[None] = c0.tolist()
        collider.velocity[None] = ((c1 - c0) / dt).tolist()
        collider.start[None] = sim.time  # the simulation's clock (it ran the pre-roll first)
        scene.head_centre = c1

    head_pool = fx.Particles(1, columns=["color"], name="head")
    head_pool.add(pos=[centre0], pinned=True, color=(0.55, 0.36, 0.27))

    def move_head(scene):
        head_pool.update([0], pos=np.asarray([scene.head_centre]))

    layers = [
        render.Layer(head_pool, "translucent", color="column", alpha=0.97, size=head.radius * 1.05),
        render.Layer(hair, "strands", energy=0.55, width=0.0012, nodes=nodes, root=(0.35, 0.2, 0.08),
                     tip=(1.0, 0.75, 0.4)),
    ]
    camera = render.Camera(eye=(0.0, 1.55, 0.95), target=(0.0, 1.5, 0.0), fov=45.0)
    look = render.Look(background=((0.01, 0.012, 0.016), (0.035, 0.04, 0.05)), tonemap="aces", exposure=1.0)
    scene = render.Scene([sim], layers, camera, look, fps=fps, before_frame=[before_frame], after_frame=[move_head])
    scene.hair, scene.nodes, scene.rest, scene.head_params = hair, nodes, rest, head
    scene.head_centre = centre0
    scene.root_directions = scalp
    return scene
