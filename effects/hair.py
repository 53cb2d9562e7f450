"""Hair: guide strands rooted on a head that sways and turns, simulated inextensible (dynamic
follow-the-leader, fx.FollowTheLeader) with bending and head collision, drawn as a groom of
interpolated children, tangent-shaded and self-shadowed over an opaque, lit head (render.Hair).

Each guide is a chain of particles, root first. Roots are pinned (inverse mass 0) and moved
kinematically with the head: each frame they get the velocity that carries them to the head's new
pose, so the solver moves them there exactly. The head is a sphere whose centre follows the sway.
The strands start combed down over the head (combed()), and a pre-roll of 1.0 s with the head still
settles them before frame 0. The older model, stretch and bend springs on a penalty head
(strands.solver = "springs"), stays as an option.
"""

import math
from typing import Literal

import numpy as np

import fx
from fx.emitters import cone_directions
from fx.errors import ParameterError
from fx.params import Params, field

CENTER = np.array([0.0, 1.6, 0.0])
# where the roots grow, in the head's frame (+z the face, +y up): a cap about SCALP_AXIS of half angle
# SCALP_ANGLE deg, less the brow (FACE_BAND: nearer the face than its z and nearer the middle than its
# |x|), so the front strands grow at the temples and frame the face instead of falling over it
SCALP_AXIS, SCALP_ANGLE = (0.0, 0.866, -0.5), 75.0
FACE_BAND = (-0.05, 0.55)
SCALP_COLOR_CAP = ((0.0, 0.8, -0.6), 90.0)  # the scalp drawn in the roots' colour (direction, half angle deg)
# linear RGB albedos: hair at (root, tip), skin
HAIR_COLORS = {
    "brown": ((0.045, 0.022, 0.01), (0.28, 0.15, 0.065)),
    "black": ((0.012, 0.01, 0.009), (0.05, 0.04, 0.034)),
    "auburn": ((0.07, 0.02, 0.008), (0.42, 0.13, 0.04)),
    "blond": ((0.25, 0.15, 0.07), (0.75, 0.55, 0.3)),
}
SKINS = {"light": (0.62, 0.42, 0.33), "medium": (0.5, 0.3, 0.22), "deep": (0.2, 0.11, 0.07)}
PREROLL = 1.0  # s of simulation before the first frame: frame 0 shows draped hair (combed, it settles in this)
COMB = (0.0, -1.0, -0.35)  # the direction strands start combed in (down, and back from the face, +z)
# m: the combed strands start this far off the head, outside its collider (0.006 m) where a segment is long
# enough to get there (a strand's first node lies one segment from its root, which is on the scalp)
COMB_CLEARANCE = 0.01
# The head's penalty stiffness relative to the stretch springs: a collider stiffer than the strands
# drags draped strands along as the head sways and stretches them; a softer one lets them slide.
COLLIDER_STIFFNESS = 0.4


SPRINGS, FTL = ("solver", "springs"), ("solver", "ftl")  # the parameters each strand solver alone reads


class StrandParams(Params):
    solver: Literal["ftl", "springs"] = field(
        "ftl", "strand solver: inextensible follow-the-leader, or stretch and bend springs", "", layout=True
    )
    count: int = field(2000, "simulated guide strands", "", ge=1, le=20000, layout=True)
    nodes: int = field(24, "particles per strand", "", ge=3, le=128, layout=True)
    length: float = field(0.26, "strand length", "m", gt=0.01, le=3.0)
    stiffness: float = field(
        25.0, "stretch spring stiffness (springs solver)", "N/m", ge=1e-3, le=1e5, applies_when=SPRINGS
    )
    bend: float = field(2.0, "bend spring stiffness (springs solver)", "N/m", ge=0.0, le=1e5, applies_when=SPRINGS)
    damping: float = field(6e-4, "spring dashpot (springs solver)", "kg/s", ge=0.0, le=10.0, applies_when=SPRINGS)
    node_mass: float = field(1e-5, "mass of each particle", "kg", ge=1e-8, le=1.0)
    rigidity: float = field(5e-7, "bending rigidity EI (ftl solver)", "N m^2", ge=0.0, le=1.0, applies_when=FTL)
    velocity_correction: float = field(
        0.9, "follow-the-leader velocity correction (ftl solver)", "", ge=0.0, le=1.0, applies_when=FTL
    )


class GroomParams(Params):
    children: int = field(10, "rendered strands per guide", "", ge=1, le=64, view=True)
    spread: float = field(1.0, "how far toward the neighbour guides a child's root lies", "", ge=0.0, le=1.0, view=True)
    clump: float = field(0.6, "pull of the children toward their guide at the tip", "", ge=0.0, le=1.0, view=True)
    length_variation: float = field(
        0.25, "how much shorter a child may be than its guide", "", ge=0.0, le=0.95, view=True
    )
    frizz: float = field(0.003, "radius of the children's helix at the tip", "m", ge=0.0, le=0.1, view=True)


class LookParams(Params):
    color: Literal["brown", "black", "auburn", "blond"] = field("brown", "hair colour", "", view=True)
    skin: Literal["light", "medium", "deep"] = field("medium", "skin tone", "")
    specular: float = field(0.25, "primary (white) highlight", "", ge=0.0, le=10.0, view=True)
    secondary: float = field(0.7, "secondary (hair-coloured) highlight", "", ge=0.0, le=10.0, view=True)
    shadows: Literal["on", "off"] = field("on", "self-shadowing from the key light (deep opacity map)", "", view=True)
    shadow_density: float = field(1.0, "opacity of a strand to the key light", "", ge=0.0, le=20.0, view=True)


class HeadParams(Params):
    radius: float = field(0.11, "head radius", "m", gt=0.01, le=2.0)
    # the head moves from frame 0 on (at rest through the pre-roll): its motion is not read before
    sway: float = field(0.12, "side-to-side sway amplitude", "m", ge=0.0, le=2.0, after_preroll=True)
    sway_frequency: float = field(0.45, "sway frequency", "Hz", ge=0.0, le=5.0, after_preroll=True)
    turn: float = field(35.0, "turn amplitude about the vertical", "deg", ge=0.0, le=180.0, after_preroll=True)
    turn_frequency: float = field(0.3, "turn frequency", "Hz", ge=0.0, le=5.0, after_preroll=True)


class HairParams(Params):
    """Parameters of the hair preset."""

    strands: StrandParams = StrandParams()
    groom: GroomParams = GroomParams()
    head: HeadParams = HeadParams()
    look: LookParams = LookParams()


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


def turned(yaw: float) -> tuple:
    """The unit quaternion (w, x, y, z) of a turn by `yaw` rad about the vertical."""
    return (math.cos(yaw / 2), 0.0, math.sin(yaw / 2), 0.0)


def scalp_directions(params: HairParams, seed: int) -> np.ndarray:
    """(count, 3) unit directions from the head's centre to each strand's root, uniform on the scalp
    (see SCALP_AXIS), in the head's rest pose: the first `count` of a seeded stream of draws on the
    cap that are not on the brow."""
    count = params.strands.count
    found, start = [], 0
    while sum(len(f) for f in found) < count:  # about 15 % of the cap is brow: one round, nearly always
        draws = cone_directions(SCALP_AXIS, SCALP_ANGLE, seed, np.arange(start, start + 2 * count), stream=1)
        brow = (draws[:, 2] > FACE_BAND[0]) & (np.abs(draws[:, 0]) < FACE_BAND[1])
        found.append(draws[~brow])
        start += 2 * count
    return np.concatenate(found)[:count]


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


def combed(roots: np.ndarray, center, clear: float, nodes: int, segment: float) -> np.ndarray:
    """(count, nodes, 3) m: strands laid from their roots along the head and then down, as if combed:
    each segment of `segment` m goes along COMB (down and a little back), or where that would enter the
    head (its upper half), along the head's surface, which the segment then keeps `clear` m off."""
    out = np.empty((len(roots), nodes, 3))
    out[:, 0] = roots
    comb = np.asarray(COMB) / np.linalg.norm(COMB)
    for j in range(1, nodes):
        r = out[:, j - 1] - center
        normal = r / np.linalg.norm(r, axis=1, keepdims=True)
        into = normal @ comb  # < 0: comb points into the head here
        step = np.where((into < 0.0)[:, None], comb - into[:, None] * normal, comb)  # along the surface there
        step /= np.maximum(np.linalg.norm(step, axis=1, keepdims=True), 1e-12)
        p = out[:, j - 1] + segment * step
        q = p - center
        distance = np.linalg.norm(q, axis=1, keepdims=True)
        p = np.where(distance < clear, center + q * (clear / distance), p)  # back out to the clear shell
        d = p - out[:, j - 1]
        out[:, j] = out[:, j - 1] + segment * d / np.linalg.norm(d, axis=1, keepdims=True)  # exactly one segment
    return out


def _strands(params: HairParams, scalp: np.ndarray):
    """The strand pool, combed down over the head from the scalp (clear of it), roots pinned."""
    st = params.strands
    rest = st.length / (st.nodes - 1)
    k = np.arange(st.nodes)
    center = head_pose(params.head, 0.0)[0]
    pos = combed(roots(params, scalp, 0.0), center, params.head.radius + COMB_CLEARANCE, st.nodes, rest)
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
        if integrator is not None:
            raise ParameterError(
                f"integrator={integrator.name!r} is not allowed with strands.solver='ftl', which steps the strands "
                "itself; add --set strands.solver=springs to choose the springs' integrator"
            )
        sim = _ftl_simulation(params, hair, rest, dt)
        move_collider = sim.integrator.move_sphere
    else:
        sim = _spring_simulation(params, hair, rest, dt, integrator)
        move_collider = sim.force_list[-1].move
    head_pool = fx.Particles(1, columns=["color", "orientation"], name="head")
    head_pool.add(pos=[head_pose(head, 0.0)[0]], pinned=True, color=SKINS[params.look.skin], orientation=[turned(0.0)])
    root_slots = np.arange(st.count) * st.nodes

    def drive_head(scene):
        """Move the roots and the collider through the coming frame, and the drawn head to its end."""
        t0 = scene.time
        (c0, _), (c1, yaw1) = head_pose(head, t0), head_pose(head, t0 + dt)
        start, end = roots(params, scalp, t0), roots(params, scalp, t0 + dt)
        hair.update(root_slots, pos=start, vel=(end - start) / dt)  # pinned: they move with their velocity
        move_collider(c0, (c1 - c0) / dt, sim.time)  # the simulation's clock: it counts the pre-roll too
        head_pool.update([0], pos=np.asarray([c1]))
        head_pool.set_columns([0], orientation=np.asarray([turned(yaw1)]))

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
    gr, lk = params.groom, params.look
    hair = render.Hair(
        pools["hair"],
        nodes=params.strands.nodes,
        head=pools["head"],
        head_radius=params.head.radius,
        groom=render.Groom(
            gr.children, gr.spread, gr.clump, gr.length_variation, gr.frizz, seed=scene.meta.get("seed", 0)
        ),
        root_color=HAIR_COLORS[lk.color][0],
        tip_color=HAIR_COLORS[lk.color][1],
        skin=SKINS[lk.skin],
        specular=lk.specular,
        secondary=lk.secondary,
        shadows=lk.shadows == "on",
        shadow_density=lk.shadow_density,
        scalp=SCALP_COLOR_CAP,
    )
    camera = render.Camera(eye=(0.42, 1.64, 0.82), target=(0.0, 1.55, 0.0), fov=38.0)
    look = render.Look(background_top=(0.05, 0.055, 0.07), background_bottom=(0.012, 0.013, 0.018), tonemap="aces")
    return render.View([hair], camera, look)


PRESET = fx.Preset(
    name="hair",
    summary="a groom on a swaying, turning head: inextensible guides, shaded, self-shadowed children",
    params=HairParams,
    scene=build_scene,
    view=build_view,
    frames=120,
    accuracy=ACCURACY,
    # the accuracy contract is the springs option's: the follow-the-leader solver steps itself (its
    # error against a fine reference is `fx bench strands --compare`)
    bench=fx.BenchSample(
        {"strands.count": 16, "strands.solver": "springs"}, warm_frames=0, horizon=15, reference_factor=4
    ),
    regression=fx.Regression(
        {"strands.count": 8}, frames=(10, 25), pos_atol=5e-5, vel_atol=5e-3, resume_at=12, fps_pos_atol=4e-3
    ),
    pools=("hair", "head"),
    emitters=(),
)
