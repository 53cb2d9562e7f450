"""Layers: how to draw one particle pool (parameters), one class per kind of primitive.

    Points   additive glowing points (sparks, splashes)
    Streaks  additive motion-blur streaks over part of the frame time (rain, fast sparks)
    Strands  additive anti-aliased polylines through consecutive slots (hair)
    Quads    opaque oriented rectangles, shaded two-sided (confetti)
    Sprites  soft translucent discs, composited order-independently (dust, a head)

The renderer draws the opaque layers first, composites the translucent ones over them, and adds
the light of the additive ones on top. Colours are linear RGB; PER_PARTICLE takes each particle's
own colour (the pool's color column) or radius (its size column).

Energy, for points and streaks, is light per particle: linear RGB summed over the pixels it covers
in a frame 512 pixels high (in a frame H pixels high it is scaled by (H / 512)^2, so an effect
looks the same at any size); a streak spreads the same energy along its length.
"""

import dataclasses

import numpy as np

from fx import validate
from fx.errors import ParameterError
from render.raster import PER_PARTICLE


def _pool(layer) -> None:
    if getattr(layer.pool, "columns", None) is None:
        raise ParameterError(f"pool={layer.pool!r} is not allowed; pass an fx.Particles pool")


def _color(layer, name: str = "color"):
    """The layer's colour: three numbers, or PER_PARTICLE with the pool's color column."""
    value = getattr(layer, name)
    if isinstance(value, str) and value == PER_PARTICLE:
        if "color" not in layer.pool.columns:
            raise ParameterError(
                f"{name}={PER_PARTICLE!r} needs the pool's color column; it has: "
                f"{', '.join(layer.pool.columns) or 'none'}"
            )
        return
    try:
        object.__setattr__(layer, name, validate.vector3(name, value))
    except ParameterError:
        raise ParameterError(f"{name}={value!r} is not allowed; use linear RGB (r, g, b) or {PER_PARTICLE!r}") from None


def _radius(layer) -> None:
    if isinstance(layer.radius, str) and layer.radius == PER_PARTICLE:
        if "size" not in layer.pool.columns:
            raise ParameterError(
                f"radius={PER_PARTICLE!r} needs the pool's size column; it has: "
                f"{', '.join(layer.pool.columns) or 'none'}"
            )
        return
    if isinstance(layer.radius, str):
        raise ParameterError(f"radius={layer.radius!r} is not allowed; use a radius in m or {PER_PARTICLE!r}")
    object.__setattr__(layer, "radius", validate.scalar("radius", layer.radius, low=0.0))


def _check_light(layer) -> None:
    """What points and streaks share: a pool, a colour, a radius, an energy and a falloff."""
    _pool(layer)
    _color(layer)
    _radius(layer)
    validate.scalar("energy", layer.energy, low=0.0)
    validate.scalar("falloff", layer.falloff, low=0.0)


def _splat(layer, raster, cam, scale: float, shutter: float, streak: bool, nearest: bool) -> None:
    """Points, or streaks over `shutter` seconds."""
    raster.points(
        layer.pool,
        cam,
        color=layer.color,
        energy=layer.energy * scale,
        radius=layer.radius,
        shutter=shutter,
        streak=shutter > 0,
        nearest=nearest,
        falloff=layer.falloff,
    )


@dataclasses.dataclass(frozen=True)
class Points:
    """Additive glowing points (parameters).

    color: linear RGB, or PER_PARTICLE. energy: light per particle (see the module docstring), >= 0.
    radius: m, the footprint's world radius, or PER_PARTICLE (bilinear below 1 px, a gaussian of
    sigma r/2 above; never smaller than 0.7 px, so a spark does not shimmer). filter: "smooth", or
    "nearest" (all light into one pixel: the cheapest, it shimmers). falloff: m; beyond this depth
    the light falls as (falloff / depth)^2, as a lit (not glowing) object's does; 0: none.
    """

    pool: object
    color: object = (1.0, 1.0, 1.0)
    energy: float = 1.0
    radius: object = 0.01
    filter: str = "smooth"
    falloff: float = 0.0
    group = "additive"
    reflected = True  # drawn again, mirrored, into a wet floor (render.Floor(reflections=True))

    def __post_init__(self):
        _check_light(self)
        validate.choice("filter", self.filter, ("smooth", "nearest"))

    def draw(self, raster, cam, scale: float, fps: float) -> None:
        _splat(self, raster, cam, scale, shutter=0.0, streak=False, nearest=self.filter == "nearest")


@dataclasses.dataclass(frozen=True)
class Streaks:
    """Additive motion-blur streaks (parameters): each particle drawn from where it was `shutter`
    of a frame ago (x - v shutter / fps) to where it is, with the energy of one point.

    color, energy, radius, falloff: as for Points. shutter: the fraction of the frame time the
    virtual shutter is open, in [0, 1].
    """

    pool: object
    color: object = (1.0, 1.0, 1.0)
    energy: float = 1.0
    radius: object = 0.01
    shutter: float = 0.5
    falloff: float = 0.0
    group = "additive"
    reflected = True  # drawn again, mirrored, into a wet floor (render.Floor(reflections=True))

    def __post_init__(self):
        _check_light(self)
        validate.scalar("shutter", self.shutter, low=0.0, high=1.0)

    def draw(self, raster, cam, scale: float, fps: float) -> None:
        _splat(self, raster, cam, scale, shutter=self.shutter / fps, streak=True, nearest=False)


@dataclasses.dataclass(frozen=True)
class Strands:
    """Additive anti-aliased polylines (parameters): strand s joins the `nodes` consecutive slots
    s * nodes ... s * nodes + nodes - 1 (the pool's capacity is a multiple of nodes).

    width: m, the strand's world width (below 1 px drawn 1 px wide and dimmed by the ratio).
    root_color, tip_color: linear RGB, blended along the strand. energy: light per square pixel
    of strand (a pixel fully covered gets energy x colour), >= 0.
    """

    pool: object
    nodes: int
    width: float = 0.002
    root_color: tuple = (1.0, 1.0, 1.0)
    tip_color: tuple = (1.0, 1.0, 1.0)
    energy: float = 1.0
    group = "additive"

    def __post_init__(self):
        _pool(self)
        validate.integer("nodes", self.nodes, low=2)
        if self.pool.capacity % self.nodes:
            raise ParameterError(f"nodes={self.nodes} does not divide the pool's capacity {self.pool.capacity}")
        validate.scalar("width", self.width, low=0.0, low_open=True)
        _color(self, "root_color")
        _color(self, "tip_color")
        validate.scalar("energy", self.energy, low=0.0)

    def draw(self, raster, cam, scale: float, fps: float) -> None:
        raster.strands(
            self.pool,
            cam,
            np.asarray(self.root_color, np.float32),
            np.asarray(self.tip_color, np.float32),
            self.energy,
            self.width,
            self.nodes,
            self.pool.capacity // self.nodes,
        )


@dataclasses.dataclass(frozen=True)
class Quads:
    """Opaque oriented rectangles (parameters), one per particle, in its body x-y plane (normal +z,
    from the orientation column), in its color column, shaded two-sided:
    brightness x (colour x (ambient + (1 - ambient) |n . l|) x side + sheen (n . h)^sheen_exponent),
    n turned to face the camera, h the half vector of the light and the view direction, side 1 for
    the face (+z) and `back` for the other side.

    extent: (width, height) m. light: the direction towards the light (normalised). ambient: the
    unlit fraction in [0, 1]. brightness: a factor >= 0. sheen: the white glint's strength >= 0 (a
    flake flashes as it turns through the mirror angle; 0: matte). sheen_exponent: its tightness,
    >= 1. back: the back side's brightness relative to the face, in [0, 1] (printed paper).
    """

    pool: object
    extent: tuple = (0.02, 0.02)
    light: tuple = (0.3, 1.0, 0.5)
    ambient: float = 0.25
    brightness: float = 1.0
    sheen: float = 0.0
    sheen_exponent: float = 40.0
    back: float = 1.0
    group = "opaque"

    def __post_init__(self):
        _pool(self)
        missing = [c for c in ("orientation", "color") if c not in self.pool.columns]
        if missing:
            raise ParameterError(
                f"quads need the pool's {' and '.join(missing)} column; it has: "
                f"{', '.join(self.pool.columns) or 'none'}"
            )
        width, height = (validate.scalar("extent", v, low=0.0, low_open=True) for v in self.extent)
        object.__setattr__(self, "extent", (width, height))
        object.__setattr__(self, "light", validate.unit_vector3("light", self.light))
        validate.scalar("ambient", self.ambient, low=0.0, high=1.0)
        validate.scalar("brightness", self.brightness, low=0.0)
        validate.scalar("sheen", self.sheen, low=0.0)
        validate.scalar("sheen_exponent", self.sheen_exponent, low=1.0, high=10000.0)
        validate.scalar("back", self.back, low=0.0, high=1.0)

    def shading(self) -> np.ndarray:
        """The resolve kernel's numbers: light, brightness, ambient, sheen, sheen exponent, back."""
        values = (*self.light, self.brightness, self.ambient, self.sheen, self.sheen_exponent, self.back)
        return np.asarray(values, np.float32)

    def draw(self, raster, cam, scale: float, fps: float) -> None:
        raster.quads_visibility(self.pool, cam, self.extent[0] / 2, self.extent[1] / 2)
        raster.quads_resolve(self.pool, cam, self.shading())


@dataclasses.dataclass(frozen=True)
class Sprites:
    """Soft translucent discs (parameters): a gaussian of opacity, peak `alpha` in [0, 1], sigma
    half the radius; composited over what is below in any order (weighted blended OIT).

    color: linear RGB, or PER_PARTICLE. radius: m, or PER_PARTICLE. soft: m, soft particles: in
    front of an opaque layer (a floor) a sprite's opacity fades as clamp(gap / soft, 0, 1) with
    the depth gap, so it thins out where it meets the surface (0: cut hard at the surface).
    """

    pool: object
    color: object = (1.0, 1.0, 1.0)
    alpha: float = 0.5
    radius: object = 0.01
    soft: float = 0.0
    group = "translucent"

    def __post_init__(self):
        _pool(self)
        _color(self)
        _radius(self)
        validate.scalar("alpha", self.alpha, low=0.0, high=1.0)
        validate.scalar("soft", self.soft, low=0.0)

    def draw(self, raster, cam, scale: float, fps: float) -> None:
        raster.sprites(self.pool, cam, color=self.color, alpha=self.alpha, radius=self.radius, soft=self.soft)


LAYERS = (Points, Streaks, Strands, Quads, Sprites)
