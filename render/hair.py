"""render.Hair: simulated guide strands drawn as a groom of interpolated children, shaded along
their tangents and self-shadowed, over and behind an opaque, lit head (parameters; the kernels are
render.hair_raster's).

A Groom says how the rendered strands grow from the guides: `children` per guide, each a blend of
its parent and the parent's two nearest neighbours on the scalp (barycentric weights drawn once,
`spread` of the way toward the neighbours), clumped toward the parent at the tip, shortened by up to
`length_variation`, wound in a small helix of radius up to `frizz` m. Every random draw is a pure
function of (seed, child): the same groom on every run.
"""

import dataclasses
import functools
import math

import numpy as np

from fx import memory, rng, validate
from fx.errors import ParameterError
from render import hair_raster

SHADOW_SIZE = 256  # texels a side of the deep opacity map
PREVIEW_CHILDREN = 3  # children a guide in a live preview (Hair.preview)
SCALP_SHADE = 0.8  # the scalp's colour: the roots', a little darker (it lies under them)
FACE = (  # the face cue: (longitude, latitude) rad of a feature's centre in the head's frame (+z
    # forward), its half sizes (rad), and the albedo factor (r, g, b) inside it
    ((0.36, 0.10), (0.16, 0.055), (0.22, 0.16, 0.14)),  # eyes
    ((-0.36, 0.10), (0.16, 0.055), (0.22, 0.16, 0.14)),
    ((0.38, 0.27), (0.2, 0.035), (0.35, 0.25, 0.2)),  # brows
    ((-0.38, 0.27), (0.2, 0.035), (0.35, 0.25, 0.2)),
    ((0.0, -0.45), (0.2, 0.045), (0.75, 0.42, 0.4)),  # mouth
    ((0.0, -0.12), (0.05, 0.16), (1.12, 1.05, 1.0)),  # the nose's ridge catches light
)


@dataclasses.dataclass(frozen=True)
class Groom:
    """How the rendered strands grow from the guides (parameters).

    children: rendered strands per guide, >= 1. spread: in [0, 1], how far toward the two neighbour
    guides a child's root may lie (0: on its parent). clump: in [0, 1], the pull toward the parent
    at the tip (clump t^0.7 at t from 0 at the root to 1 at the tip). length_variation: in [0, 0.95],
    a child is 1 - length_variation u of its guide's length, u uniform (each guide's first child is
    its full length, on it). frizz: m >= 0, the radius
    at the tip of a helix of 2.5 turns about the parent. seed: the draws' seed.
    """

    children: int = 10
    spread: float = 1.0
    clump: float = 0.4
    length_variation: float = 0.25
    frizz: float = 0.003
    seed: int = 0

    def __post_init__(self):
        validate.integer("children", self.children, low=1, high=64)
        validate.scalar("spread", self.spread, low=0.0, high=1.0)
        validate.scalar("clump", self.clump, low=0.0, high=1.0)
        validate.scalar("length_variation", self.length_variation, low=0.0, high=0.95)
        validate.scalar("frizz", self.frizz, low=0.0, high=0.1)
        validate.integer("seed", self.seed, low=0)


@dataclasses.dataclass(frozen=True)
class Hair:
    """Guide strands drawn as a groom over a head (parameters).

    guides: the strands' pool, `nodes` consecutive slots a strand, root first. head: a pool whose
    first particle is the head's centre (and, with an orientation column, its turn: +z is the
    face); head_radius: m, the drawn sphere (children are kept outside it).
    groom: a Groom. width: m, a strand's width: it sets how much light a strand stops in the shadow
    map (a strand is drawn thinner than a pixel, one subpixel in each pixel it crosses, at any width).
    root_color, tip_color: linear RGB albedo, blended along the strand, varied per strand by
    +-tint_variation. skin: linear RGB albedo of the head. light: the direction toward the key
    light; light_intensity: its strength; ambient: the sky's. specular, secondary: the weights of
    the primary (white) and secondary (hair-coloured) highlights; shininess: their exponents.
    shadows: self-shadowing from the deep opacity map; shadow_density: its opacity per strand
    (a fibre's extinction relative to an opaque one). supersample: subpixels a side (1 to 4).
    scalp: (direction (3,), half angle in degrees) of the cap in the head's frame (+z the face, +y up)
    where the roots grow, drawn in the roots' colour, or None.
    """

    guides: object
    nodes: int
    head: object
    head_radius: float
    groom: Groom = Groom()
    width: float = 7e-5
    root_color: tuple = (0.045, 0.022, 0.01)
    tip_color: tuple = (0.28, 0.15, 0.065)
    tint_variation: float = 0.25
    skin: tuple = (0.5, 0.3, 0.22)
    light: tuple = (-0.5, 0.75, 0.45)
    light_intensity: float = 1.3
    ambient: float = 0.1
    specular: float = 0.22
    secondary: float = 0.45
    shininess: tuple = (140.0, 24.0)
    shadows: bool = True
    shadow_density: float = 1.0
    supersample: int = 2
    scalp: object = None
    group = "opaque"

    def __post_init__(self):
        for name in ("guides", "head"):
            if getattr(getattr(self, name), "columns", None) is None:
                raise ParameterError(f"{name}={getattr(self, name)!r} is not allowed; pass an fx.Particles pool")
        validate.integer("nodes", self.nodes, low=3)
        if self.guides.capacity % self.nodes:
            raise ParameterError(f"nodes={self.nodes} does not divide the guides' capacity {self.guides.capacity}")
        if not isinstance(self.groom, Groom):
            raise ParameterError(f"groom={self.groom!r} is not allowed; use render.Groom")
        validate.scalar("head_radius", self.head_radius, low=0.0, low_open=True)
        validate.scalar("width", self.width, low=0.0, low_open=True)
        for name in ("root_color", "tip_color", "skin"):
            object.__setattr__(self, name, validate.vector3(name, getattr(self, name)))
        object.__setattr__(self, "light", validate.unit_vector3("light", self.light))
        validate.scalar("tint_variation", self.tint_variation, low=0.0, high=0.9)
        for name in ("light_intensity", "ambient", "specular", "secondary", "shadow_density"):
            validate.scalar(name, getattr(self, name), low=0.0)
        for value in self.shininess:
            validate.scalar("shininess", value, low=1.0, high=10000.0)
        validate.integer("supersample", self.supersample, low=1, high=4)
        if self.guides.count != self.guides.capacity:
            raise ParameterError(
                f"the guides' pool holds {self.guides.count} particles in {self.guides.capacity} slots; "
                "render.Hair draws every slot as a strand node, so fill the pool"
            )
        if self.scalp is not None:
            try:
                direction, angle = self.scalp
            except (TypeError, ValueError):
                raise ParameterError(f"scalp={self.scalp!r} is not allowed; use (direction, half angle deg)") from None
            unit = validate.unit_vector3("scalp direction", direction)
            object.__setattr__(self, "scalp", (unit, validate.scalar("scalp half angle", angle, low=0.0, high=180.0)))
        guides = self.guides.capacity // self.nodes
        count = guides * self.groom.children
        # (5.8 MB for the default groom: on small pages, see fx.memory)
        object.__setattr__(self, "points", memory.small_pages((count * self.nodes, 3), np.float32))
        object.__setattr__(self, "seen", memory.small_pages(count * (self.nodes - 1), np.uint8))  # segments shown
        object.__setattr__(self, "shaded", memory.small_pages((count * (self.nodes - 1), 3), np.float32))  # RGB
        built = self.guides.state()["pos"]  # the guides as built: their roots and rest segment
        object.__setattr__(self, "tables", _groom_tables(built, self.nodes, self.groom, self.tint_variation))
        object.__setattr__(self, "segment", float(np.linalg.norm(built[1] - built[0])))
        shade = [self.light_intensity, self.ambient, self.specular, self.shininess[0], self.secondary]
        object.__setattr__(self, "shade", np.array([*shade, self.shininess[1]], np.float32))  # kernel numbers
        object.__setattr__(self, "colors", np.array([*self.root_color, *self.tip_color], np.float32))
        scalp = SCALP_SHADE * np.asarray(self.root_color)
        object.__setattr__(self, "skin_colors", np.array([*self.skin, *scalp], np.float32))

    def preview(self) -> "Hair":
        """A draft for live previews, as a viewport's display amount: at most PREVIEW_CHILDREN children a
        guide (the renders keep the whole groom). It keeps the layer's samples a pixel: at one, a
        320x240 preview's hair edges are stair steps, for about a quarter less of its drawing."""
        groom = dataclasses.replace(self.groom, children=min(self.groom.children, PREVIEW_CHILDREN))
        return dataclasses.replace(self, groom=groom)

    @property
    def strand_count(self) -> int:
        """Rendered strands: guides x children."""
        return len(self.points) // self.nodes

    def draw(self, raster, cam, scale: float, fps: float) -> None:
        for step in self.passes(raster, cam).values():
            step()

    def passes(self, raster, cam) -> dict:
        """The frame's passes in order, by name (children, shadow map, visibility, resolve): draw()
        runs them all; `fx bench hair` times each."""
        buffers = _buffers(raster, self.supersample)
        head = _head_values(self.head, self.head_radius, cam, self.scalp)
        light = _light_values(self.light, head, self.nodes, self.segment)
        tables, points = self.tables, self.points

        def children():
            buffers.children(
                self.guides.arena,
                self.guides.base,
                self.nodes,
                tables["parents"],
                tables["weights"],
                tables["lam"],
                tables["phase"],
                tables["profile"],
                head,
                self.groom.frizz,
                points,
            )

        def shadow_map():
            if self.shadows:
                texel = 2.0 * light[12] / SHADOW_SIZE
                opacity = self.shadow_density * self.width * self.segment / texel**2
                # a guide's children lie together: every stride-th of them stands for the rest, so no
                # guide with children goes without a shadow
                stride = min(hair_raster.SHADOW_STRIDE, self.groom.children)
                buffers.shadow_map(points, self.nodes, light, opacity, stride)

        def visibility():
            buffers.visibility(points, self.nodes, cam, head)

        def resolve():
            shadows = int(self.shadows)
            buffers.shade_seen(
                self.seen,
                self.shaded,
                points,
                self.nodes,
                cam,
                light,
                head,
                self.colors,
                tables["tints"],
                self.shade,
                shadows,
            )
            buffers.resolve(
                raster.hdr, self.shaded, cam, light, head, self.skin_colors, self.shade, _FACE_TABLE, shadows
            )

        return {"children": children, "shadow map": shadow_map, "visibility": visibility, "resolve": resolve}


def _face_table() -> np.ndarray:
    """FACE as the kernel reads it: centre (2), half sizes (2), albedo factor (3) a row."""
    return np.array([[*c, *r, *a] for c, r, a in FACE], np.float32)


_FACE_TABLE = _face_table()


def _buffers(raster, supersample: int):
    """The raster's hair buffers for this supersampling, made on first use (their kernels compile once)."""
    key = ("hair", supersample)
    if key not in raster.extras:
        raster.extras[key] = hair_raster.HairRaster(raster.width, raster.height, supersample, SHADOW_SIZE)
    return raster.extras[key]


def _head_values(pool, radius: float, cam: np.ndarray, scalp) -> np.ndarray:
    """centre (3), radius, cos and sin of the turn about +y (from the orientation column, if any),
    the pixels (i0, i1, j0, j1) of a box on screen that holds the head, neck and shoulders, pixels
    per metre at the head, the scalp (its centre's direction in the head's frame and the cosine of
    its half angle; 2: none), then the boxes of the head, the neck and the shoulders alone."""
    state = pool.state()
    yaw = 0.0
    if "orientation" in state:
        w, _, y, _ = state["orientation"][0]
        yaw = 2.0 * math.atan2(y, w)
    centre = state["pos"][0]
    z = float((centre - cam[0:3]) @ cam[9:12])
    ppm = 0.0 if z <= cam[16] else (cam[12] if cam[15] else cam[12] / z)
    r = radius
    neck_top = centre + r * np.array([0.0, -hair_raster.NECK_TOP, -hair_raster.NECK_BACK])
    neck_bottom = centre + r * np.array([0.0, -hair_raster.NECK_BOTTOM, -hair_raster.NECK_BACK])
    neck_reach = 0.5 * float(np.linalg.norm(neck_top - neck_bottom)) + hair_raster.NECK_RADIUS * r
    torso = hair_raster.TORSO
    boxes = [
        _screen_box(cam, centre, r),
        _screen_box(cam, 0.5 * (neck_top + neck_bottom), neck_reach),
        _screen_box(cam, centre + r * np.asarray(torso[:3]), r * max(torso[3:])),
    ]
    seen = [b for b in boxes if b[0] <= b[1]] or [(1.0, 0.0, 1.0, 0.0)]  # an empty box widens no union
    union = (min(b[0] for b in seen), max(b[1] for b in seen), min(b[2] for b in seen), max(b[3] for b in seen))
    cap = (0.0, 1.0, 0.0, 2.0) if scalp is None else (*scalp[0], math.cos(math.radians(scalp[1])))
    values = [*centre, radius, math.cos(yaw), math.sin(yaw), *union, ppm, *cap, *boxes[0], *boxes[1], *boxes[2]]
    return np.array(values, np.float32)


def _screen_box(cam: np.ndarray, centre, reach: float) -> tuple:
    """(i0, i1, j0, j1) pixels that hold the sphere of `reach` m about centre on screen (empty where
    it is not wholly in front of the near plane: such a frame traces no body)."""
    d = np.asarray(centre, np.float64) - cam[0:3]
    z = float(d @ cam[9:12])
    if z - reach <= cam[16]:
        return (1.0, 0.0, 1.0, 0.0)
    scale = cam[12] if cam[15] else cam[12] / z
    px, py = cam[13] + scale * float(d @ cam[3:6]), cam[14] + scale * float(d @ cam[6:9])
    # the outline of a sphere seen from z reaches out r z / sqrt(z^2 - r^2) on the image plane at z
    spread = (cam[12] * reach if cam[15] else cam[12] * reach / math.sqrt(max(z * z - reach * reach, 1e-12))) + 2.0
    return (px - spread, px + spread, py - spread, py + spread)


def _light_values(light, head, nodes: int, segment: float) -> np.ndarray:
    """The deep opacity map's frame: centre (the head's), right, up, travel direction, half extent
    (m: the head and a strand's reach), layer depth (m)."""
    travel = -np.asarray(light, np.float64)
    right = np.cross(travel, (0.0, 1.0, 0.0))
    if np.linalg.norm(right) < 1e-6:
        right = np.cross(travel, (1.0, 0.0, 0.0))
    right /= np.linalg.norm(right)
    up = np.cross(right, travel)
    reach = head[3] + (nodes - 1) * segment * 1.15
    out = np.zeros(16, np.float32)
    out[0:3], out[3:6], out[6:9], out[9:12] = head[:3], right, up, travel
    out[12] = reach
    out[13] = 0.02 * reach  # the first layer: the outer strands, whose shadows matter most
    return out


def _groom_tables(positions: np.ndarray, nodes: int, groom: Groom, tint_variation: float) -> dict:
    """The per-child and per-node numbers the children kernel reads (see hair_raster), from the guides'
    (n, 3) positions as built."""
    count = len(positions) // nodes
    roots = positions[::nodes].astype(np.float64)
    neighbours = _neighbours(roots.tobytes(), count)
    children = count * groom.children
    parent = np.repeat(np.arange(count), groom.children)
    index = np.arange(children)
    a, b = rng.uniform_np(groom.seed, index, 1), rng.uniform_np(groom.seed, index, 2)
    fold = a + b > 1.0  # (a, b) uniform in the triangle a + b <= 1
    a, b = np.where(fold, 1.0 - a, a), np.where(fold, 1.0 - b, b)
    a, b = groom.spread * a, groom.spread * b
    first = index % groom.children == 0  # each guide's first child follows the guide: its own weight, full length
    a, b = np.where(first, 0.0, a), np.where(first, 0.0, b)
    angle = 2.0 * math.pi * rng.uniform_np(groom.seed, index, 3)
    t = np.arange(nodes) / (nodes - 1)
    turns = 2.0 * math.pi * hair_raster.FRIZZ_TURNS * t
    return {
        "parents": np.stack([parent, neighbours[parent, 0], neighbours[parent, 1]], -1).astype(np.int32),
        "weights": np.stack([1.0 - a - b, a, b], -1).astype(np.float32),
        "lam": np.where(first, 1.0, 1.0 - groom.length_variation * rng.uniform_np(groom.seed, index, 4)).astype(
            np.float32
        ),
        "phase": np.stack([np.cos(angle), np.sin(angle)], -1).astype(np.float32),
        "profile": np.stack([groom.clump * t**hair_raster.CLUMP_SHAPE, np.cos(turns), np.sin(turns), t], -1).astype(
            np.float32
        ),
        "tints": (1.0 + tint_variation * (2.0 * rng.uniform_np(groom.seed, index, 5) - 1.0)).astype(np.float32),
    }


@functools.lru_cache(maxsize=8)
def _neighbours(roots: bytes, count: int) -> np.ndarray:
    """(count, 2) the two nearest other roots of each root (cached: a re-tune keeps the scalp)."""
    points = np.frombuffer(roots, np.float64).reshape(count, 3)
    if count < 3:
        return np.zeros((count, 2), np.int64) + np.arange(count)[:, None]
    out = np.empty((count, 2), np.int64)
    for start in range(0, count, 512):  # in blocks: count^2 distances at once would be large
        block = points[start : start + 512]
        # (dx^2 + dy^2) + dz^2 axis by axis: the bits of summing the squared differences' last axis, 3x faster
        dx, dy, dz = (block[:, k, None] - points[None, :, k] for k in range(3))
        d2 = dx * dx + dy * dy + dz * dz
        d2[np.arange(len(block)), start + np.arange(len(block))] = np.inf
        out[start : start + len(block)] = np.argpartition(d2, 2, axis=1)[:, :2]
    return out
