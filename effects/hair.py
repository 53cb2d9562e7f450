"""Hair: strands pinned to a head that sways and turns, with stretch and bend springs, collision
with the head, and anti-aliased strands shaded from root to tip.

Each strand is a chain of particles: stretch springs join neighbours, softer bend springs join
every second node. Roots are pinned (inverse mass 0) and moved kinematically with the head:
each frame they get the velocity that carries them to the head's new pose, so the integrator
moves them there exactly. The head is a penalty sphere whose centre follows the sway. A pre-roll
of 1.5 s with the head still lets the strands drape before frame 0.
"""

import math
from typing import Literal

import numpy as np

import fx
from fx.emitters import cone_directions
from fx.params import Params, field

CENTER = np.array([0.0, 1.6, 0.0])
SKIN = (0.55, 0.36, 0.27)
PREROLL = 1.5  # s of simulation before the first frame: frame 0 shows draped hair
# The head's penalty stiffness relative to the stretch springs: a collider stiffer than the strands
# drags draped strands along as the head sways and stretches them; a softer one lets them slide.
COLLIDER_STIFFNESS = 0.4


class StrandParams(Params):
    solver: Literal["springs", "ftl"] = field(
        "springs", "strand solver: stretch and bend springs, or inextensible follow-the-leader", "", layout=True
    )
    count: int = field(240, "strands", "", ge=1, le=20000, layout=True)
    nodes: int = field(14, "particles per strand", "", ge=3, le=128, layout=True)
    length: float = field(0.26, "strand length", "m", gt=0.01, le=3.0)
    stiffness: float = field(25.0, "stretch spring stiffness", "N/m", ge=1e-3, le=1e5)
    bend: float = field(2.0, "bend spring stiffness", "N/m", ge=0.0, le=1e5)
    damping: float = field(6e-4, "spring dashpot", "kg/s", ge=0.0, le=10.0)
    node_mass: float = field(1e-5, "mass of each particle", "kg", ge=1e-8, le=1.0)
    rigidity: float = field(3e-6, "bending rigidity EI (ftl solver)", "N m^2", ge=0.0, le=1.0)
    velocity_correction: float = field(0.9, "follow-the-leader velocity correction (ftl solver)", "", ge=0.0, le=1.0)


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


# the largest position error accepted for any node at a frame time: 2.5 px at the default camera
# (strands sliding over the penalty head converge unevenly; float32 rounding in the stiff springs
# alone leaves about 1 mm over 0.5 s)
ACCURACY = fx.Accuracy(tolerance_m=5e-3, integrator="symplectic_euler", substeps="auto")


def head_pose(head: HeadParams, t: float):
    """(center in m, yaw in rad) of the head at time t s; at rest before t = 0 (the pre-roll)."""
    t = max(t, 0.0)
    center = CENTER + [head.sway * math.sin(2 * math.pi * head.sway_frequency * t), 0.0, 0.0]
    yaw = math.radians(head.turn) * math.sin(2 * math.pi * head.turn_frequency * t)
    return center, yaw


def yawed(directions, angle: float):
    """Directions (n, 3) turned by `angle` rad about the vertical."""
    c, s = math.cos(angle), math.sin(angle)
    rot = np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return directions @ rot.T


def scalp_directions(params: HairParams, seed: int) -> np.ndarray:
    """(count, 3) unit directions from the head's centre to each strand's root, uniform on a cap
    over the top and back of the scalp (in the head's rest pose)."""
    return cone_directions((0.0, 0.55, -0.83), 62.0, seed, np.arange(params.strands.count), stream=1)


def roots(params: HairParams, scalp: np.ndarray, t: float) -> np.ndarray:
    """(count, 3) m, where the roots are at time t."""
    center, yaw = head_pose(params.head, t)
    return center + params.head.radius * yawed(scalp, yaw)


def _springs(count: int, nodes: int, rest: float, st: StrandParams) -> list:
    """Stretch springs between neighbours, bend springs between every second node (there at any
    stiffness, 0 too, so every value runs the same compiled kernels)."""
    base = (np.arange(count) * nodes)[:, None]
    k = np.arange(nodes)
    pairs = [np.stack([base + k[:-1], base + k[1:]], -1).reshape(-1, 2), np.stack([base + k[:-2], base + k[2:]], -1)]
    return [
        fx.Springs(pairs[0], rest=rest, ks=st.stiffness, kd=st.damping),
        fx.Springs(pairs[1].reshape(-1, 2), rest=2 * rest, ks=st.bend, kd=0.5 * st.damping),
    ]


def _strands(params: HairParams, scalp: np.ndarray):
    """The strand pool, straight out from the scalp (clear of the head), roots pinned."""
    st = params.strands
    rest = st.length / (st.nodes - 1)
    k = np.arange(st.nodes)
    start = roots(params, scalp, 0.0)
    pos = start[:, None, :] + k[None, :, None] * rest * yawed(scalp, head_pose(params.head, 0.0)[1])[:, None, :]
    hair = fx.Particles(st.count * st.nodes, name="hair")
    hair.add(pos=pos.reshape(-1, 3), mass=st.node_mass, pinned=np.tile(k == 0, st.count))
    return hair, rest


def _ftl_simulation(params: HairParams, hair: fx.Particles, rest: float, dt: float):
    """The strands on the inextensible follow-the-leader solver (fx.strands): gravity and air drag
    as forces, bending and the head sphere in the solver."""
    st, head = params.strands, params.head
    solver = fx.FollowTheLeader(
        st.nodes,
        rest,
        rigidity=st.rigidity,
        velocity_correction=st.velocity_correction,
        sphere=(head.radius + 0.006, head_pose(head, 0.0)[0]),
    )
    return fx.strand_simulation(hair, [fx.Gravity(), fx.Drag(4.0 * st.node_mass)], solver, dt)


def build_scene(params: HairParams, seed: int = 0, fps: float = 30.0, integrator=None) -> fx.Scene:
    dt = 1.0 / fps
    st, head = params.strands, params.head
    scalp = scalp_directions(params, seed)
    hair, rest = _strands(params, scalp)
    if st.solver == "ftl":
        sim = _ftl_simulation(params, hair, rest, dt)
        move_collider = sim.integrator.move_sphere
    else:
        sim = _spring_simulation(params, hair, rest, dt, integrator)
        move_collider = sim.force_list[-1].move
    head_pool = fx.Particles(1, columns=["color"], name="head")
    head_pool.add(pos=[head_pose(head, 0.0)[0]], pinned=True, color=SKIN)
    root_slots = np.arange(st.count) * st.nodes

    def drive_head(scene):
        """Move the roots and the collider through the coming frame, and the drawn head to its end."""
        t0 = scene.time
        (c0, _), (c1, _) = head_pose(head, t0), head_pose(head, t0 + dt)
        start, end = roots(params, scalp, t0), roots(params, scalp, t0 + dt)
        hair.update(root_slots, pos=start, vel=(end - start) / dt)  # pinned: they move with their velocity
        move_collider(c0, (c1 - c0) / dt, sim.time)  # the simulation's clock: it counts the pre-roll too
        head_pool.update([0], pos=np.asarray([c1]))

    return fx.Scene([sim], before_frame=[drive_head], pools=[head_pool], prewarm=PREROLL, fps=fps)


def _spring_simulation(params: HairParams, hair: fx.Particles, rest: float, dt: float, integrator):
    """The strands on stretch and bend springs with a penalty head (the collider is the last force)."""
    st, head = params.strands, params.head
    stretch, bend = _springs(st.count, st.nodes, rest, st)
    collider = fx.MovingSphere(
        head.radius + 0.006,
        stiffness=COLLIDER_STIFFNESS * st.stiffness,
        damping=0.5 * st.damping,
        center=head_pose(head, 0.0)[0],
    )
    forces = [fx.Gravity(), stretch, fx.Drag(4.0 * st.node_mass), bend, collider]  # air drag: strands settle in ~0.3 s
    return ACCURACY.simulation(hair, forces, dt, integrator)


def build_view(params: HairParams, scene: fx.Scene):
    import render  # here, not at the top: simulating a preset never loads the renderer

    pools = scene.pools()
    layers = [
        render.Sprites(pools["head"], color=render.PER_PARTICLE, alpha=0.97, radius=params.head.radius * 1.05),
        render.Strands(
            pools["hair"],
            nodes=params.strands.nodes,
            width=0.0012,
            root_color=(0.35, 0.2, 0.08),
            tip_color=(1.0, 0.75, 0.4),
            energy=0.55,
        ),
    ]
    camera = render.Camera(eye=(0.0, 1.55, 0.95), target=(0.0, 1.5, 0.0), fov=45.0)
    look = render.Look(background_top=(0.035, 0.04, 0.05), background_bottom=(0.01, 0.012, 0.016), tonemap="aces")
    return render.View(layers, camera, look)


PRESET = fx.Preset(
    name="hair",
    summary="strands on a swaying, turning head: stretch and bend springs, head collision",
    params=HairParams,
    scene=build_scene,
    view=build_view,
    frames=120,
    accuracy=ACCURACY,
    bench=fx.BenchSample({"strands.count": 16}, warm_frames=0, horizon=15, reference_factor=4),
    regression=fx.Regression(
        {"strands.count": 8}, frames=(10, 25), pos_atol=5e-3, vel_atol=0.5, resume_at=12, fps_pos_atol=4e-3
    ),
    pools=("hair", "head"),
    emitters=(),
)
