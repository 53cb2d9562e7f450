"""Floor: a lit horizontal ground plane, traced per pixel, that takes shadows and can be wet.

Each pixel's camera ray d from the eye e meets the plane y = h at t = (h - e_y) / d_y (rays that
point up, or start below the plane, miss it). At the hit point P = e + t d the floor's colour is

    albedo(P) x (ambient + (1 - ambient) max(l_y, 0) x exp(-occlusion)) x key

faded into the background with distance as fog f = exp(-t / fade): colour f + background (1 - f).

- patterns (albedo(P), world units): "plain"; "grid" (lines `line` m wide every `spacing` m);
  "tiles" (a checker of two tones with grout lines); "boards" (planks along z, each its own tone,
  with grain); all times a value noise of `grain` depth. A pattern whose period is smaller than a
  pixel's footprint on the floor (t / (f |d_y|) m) fades to its mean, so it does not alias.
- shadows: each live particle of `shadow_pool` casts a soft blob where the ray from it towards the
  light meets the floor, P_s = x - l (x_y - h) / l_y, of world radius
  sqrt(r^2 |n . l| + (softness (x_y - h))^2) (n its normal when it has an orientation: a flake
  edge-on to the light casts a thin shadow; the penumbra widens with height), peak optical depth
  `shadow` x (r^2 |n . l|) / radius^2, splatted as a gaussian (sigma = radius / 2) squashed by
  |d_y| vertically (the floor is seen at an angle). Blobs add as optical depth, so overlaps darken
  towards black without clipping.
- it keeps its albedo (times the fog) per pixel, which a light shaft lights where it lands.
- lamps: point lights at given places (street lamps) light the floor, albedo x power max(l_y, 0) / d^2
  (l towards the lamp, d its distance), and a wet floor mirrors them in a glossy lobe about the
  reflected view ray r: R power gloss / (2 pi s) exp(-gloss (a^2 + (e / s)^2) / 2) / d^2, a and e the
  angles between r and l across (azimuth) and up (sin of elevation), s = STREAK, R the reflectance
  below: the lobe is s times longer up than across, the long streaks of light on a wet road (its
  rough film of water smears each mirror image towards the eye). Lamps do not move, so they are part
  of the trace.
- wet: the fraction of light it reflects, Schlick's R = F0 + (1 - F0)(1 - |d_y|)^5 with F0 = 0.02
  (water), times wetness (and, with puddles, a value-noise mask of them): it reflects the sky (the
  background's gradient, its bottom colour at grazing angles) and, with `reflections`, the additive
  layers, drawn through the mirrored camera into a reflection buffer that is added times R per
  pixel. A wet floor is darker (albedo x (1 - wet / 2)).
"""

import dataclasses

import numpy as np
import taichi as ti

from fx import validate, vec3
from fx.errors import ParameterError
from fx.quat import rotate
from render import floor_retrace, floor_trace
from render.floor_trace import HEIGHT, LIGHT, SHADOW, SHADOW_RADIUS, SOFTNESS
from render.raster import REFLECTION_SHRINK, camera_project, upsampled

PATTERNS = ("plain", "grid", "tiles", "boards")
MAX_LAMPS = 16


@dataclasses.dataclass(frozen=True)
class Floor:
    """A ground plane (parameters). height: m. color: linear RGB albedo. pattern: one of PATTERNS,
    `spacing` m apart, `contrast` in [0, 1] deep, grid lines `line` m wide; grain: the value
    noise's depth in [0, 1]. light: the direction towards the key light (l_y > 0), key: its
    strength, ambient: the unlit fraction in [0, 1]. fade: m, the fog distance (0: no fog).
    shadow_pool: an fx.Particles pool whose particles cast shadows (None: none), shadow_radius: m,
    each caster's radius, shadow: the blobs' strength >= 0, softness: the penumbra's growth per m
    of height. wet: wetness in [0, 1] (0: dry, no reflections); puddles: the fraction of the floor
    under standing water in [0, 1] (1: all of it), puddle_size: m. reflections: whether the additive
    layers are drawn again, mirrored, into a wet floor (one more pass of their kernels a frame)."""

    height: float = 0.0
    color: tuple = (0.3, 0.3, 0.3)
    pattern: str = "plain"
    spacing: float = 1.0
    contrast: float = 0.3
    line: float = 0.02
    grain: float = 0.0
    light: tuple = (0.3, 1.0, 0.5)
    key: float = 1.0
    ambient: float = 0.35
    fade: float = 0.0
    shadow_pool: object = None
    shadow_radius: float = 0.02
    shadow: float = 0.6
    softness: float = 0.05
    wet: float = 0.0
    puddles: float = 1.0
    puddle_size: float = 1.5
    reflections: bool = False
    lamps: tuple = ()
    lamp_color: tuple = (1.0, 0.62, 0.3)
    lamp_power: float = 10.0
    gloss: float = 60.0
    group = "opaque"

    def __post_init__(self):
        validate.scalar("height", self.height)
        object.__setattr__(self, "color", validate.rgb("color", self.color))
        validate.choice("pattern", self.pattern, PATTERNS)
        validate.scalar("spacing", self.spacing, low=0.0, low_open=True)
        validate.scalar("contrast", self.contrast, low=0.0, high=1.0)
        validate.scalar("line", self.line, low=0.0)
        validate.scalar("grain", self.grain, low=0.0, high=1.0)
        object.__setattr__(self, "light", validate.unit_vector3("light", self.light))
        if self.light[1] <= 0.0:
            raise ParameterError(
                f"light={self.light} is not allowed; the floor's key light must come from above (y > 0)"
            )
        validate.scalar("key", self.key, low=0.0)
        validate.scalar("ambient", self.ambient, low=0.0, high=1.0)
        validate.scalar("fade", self.fade, low=0.0)
        if self.shadow_pool is not None and getattr(self.shadow_pool, "columns", None) is None:
            raise ParameterError(f"shadow_pool={self.shadow_pool!r} is not allowed; pass an fx.Particles pool or None")
        validate.scalar("shadow_radius", self.shadow_radius, low=0.0)
        validate.scalar("shadow", self.shadow, low=0.0)
        validate.scalar("softness", self.softness, low=0.0)
        validate.scalar("wet", self.wet, low=0.0, high=1.0)
        validate.scalar("puddles", self.puddles, low=0.0, high=1.0)
        validate.scalar("puddle_size", self.puddle_size, low=0.0, low_open=True)
        validate.flag("reflections", self.reflections)
        try:
            lamps = np.asarray(self.lamps, dtype=float).reshape(-1, 3)
        except (TypeError, ValueError):
            raise ParameterError(
                f"lamps={self.lamps!r} is not allowed; give lamp positions ((x, y, z), ...) in m"
            ) from None
        if len(lamps) > MAX_LAMPS or not np.all(np.isfinite(lamps)):
            raise ParameterError(f"lamps={self.lamps!r} is not allowed; give at most {MAX_LAMPS} finite positions")
        object.__setattr__(self, "lamps", tuple(tuple(float(c) for c in row) for row in lamps))
        object.__setattr__(self, "lamp_color", validate.rgb("lamp_color", self.lamp_color))
        validate.scalar("lamp_power", self.lamp_power, low=0.0)
        validate.scalar("gloss", self.gloss, low=1.0, high=100000.0)

    def values(self) -> np.ndarray:
        """The trace's and the kernels' numbers (run-time data: a new floor compiles nothing), in the
        order render.floor_trace names (HEIGHT, COLOR, ..., LAMP_AT)."""
        return np.asarray(
            (
                self.height,
                *self.color,
                PATTERNS.index(self.pattern),
                self.spacing,
                self.contrast,
                self.line,
                self.grain,
                *self.light,
                self.key,
                self.ambient,
                self.fade,
                self.shadow_radius,
                self.shadow,
                self.softness,
                self.wet,
                self.puddles,
                self.puddle_size,
                len(self.lamps),
                self.lamp_power,
                self.gloss,
                *self.lamp_color,
                *[c for lamp in self.lamps for c in lamp],
            ),
            np.float32,
        )

    def draw(self, raster, cam, scale: float, fps: float) -> None:
        kernels = floor_raster(raster)
        values = self.values()
        pool = self.shadow_pool
        if pool is not None:
            oriented = "orientation" in pool.columns
            kernels.shadows(pool.arena, pool.base, pool.capacity, cam, values, oriented)
        shadowed = pool is not None
        kernels.trace_if_changed(cam, values, raster.background, raster.camera_moves)
        # without reflections the frame stands in for the (absent) reflection buffer, unread
        reflection = raster.reflection if self.reflections else raster.hdr
        kernels.shade(raster.hdr, raster.depth, kernels.traced, reflection, self.reflections, shadowed)
        raster.floor_drawn = True


def floor_raster(raster) -> "FloorRaster":
    """The floor's buffers and kernels for this frame size, made on first use."""
    if "floor" not in raster.extras:
        raster.extras["floor"] = FloorRaster(raster.width, raster.height)
    return raster.extras["floor"]


@ti.func
def _vector(a: ti.template(), at: ti.template(), i, j):
    """Planes at, at + 1, at + 2 of a (k, W, H) array at pixel (i, j), as a vector."""
    return ti.Vector([a[at, i, j], a[at + 1, i, j], a[at + 2, i, j]])


@ti.data_oriented
class FloorRaster:
    """The floor's buffers at one frame size. What does not change from frame to frame under a still
    camera is traced once and kept (trace_if_changed, again whenever the camera, the floor's numbers
    or the background change), as render.floor_trace's planes: per pixel the floor's depth (FAR off
    it), the light it sends fully lit (constant: key and ambient light, the sky it reflects, the fog),
    the key light's part that shadows dim (keyed), its albedo and reflectance. Each frame `shade`
    composes them with the shadows' optical depth: hdr = constant - keyed (1 - exp(-occlusion))."""

    def __init__(self, width: int, height: int):
        self.width, self.height = width, height
        self.occlusion = ti.field(ti.f32, (width, height))
        self.traced = self.albedo = None  # render.floor_trace's arrays of planes, [i, j] like the frame
        self.traced_for = None

    def trace_if_changed(self, cam, values, background, camera_moves: bool) -> None:
        """Trace again if the camera, the floor's numbers or the background changed: in NumPy, or,
        under a moving camera (which traces every frame), with render.floor_retrace's kernel into
        the same arrays once they are there."""
        background = np.asarray(background, np.float32)
        key = (cam.tobytes(), values.tobytes(), background.tobytes())
        if key == self.traced_for:
            return
        if camera_moves and self.traced is not None:
            floor_retrace.retrace(cam, values, background, self.traced, self.albedo)
        else:
            self.traced, self.albedo = floor_trace.trace(cam, values, background, self.width, self.height)
        self.traced_for = key

    @ti.kernel
    def shadows(
        self,
        p: ti.template(),
        base: ti.i32,
        n: ti.i32,
        cam: ti.types.ndarray(),
        values: ti.types.ndarray(),
        oriented: ti.template(),
    ):
        """Each live particle's shadow blob into `occlusion` (see the module docstring)."""
        h = values[HEIGHT]
        light = ti.Vector([values[LIGHT], values[LIGHT + 1], values[LIGHT + 2]])
        r0, strength, softness = values[SHADOW_RADIUS], values[SHADOW], values[SOFTNESS]
        for k in range(base, base + n):
            if p.alive[k]:
                x = ti.cast(p.pos[k], ti.f32)
                above = ti.max(x[1] - h, 0.0)
                spot = x - light * (above / light[1])
                spot[1] = h
                area = r0 * r0
                if ti.static(oriented):
                    normal = rotate(ti.cast(p.orientation[k], ti.f32), ti.Vector([0.0, 0.0, 1.0]))
                    area *= ti.max(ti.abs(vec3.dot(normal, light)), 0.05)
                radius = ti.sqrt(area + (softness * above) ** 2)
                px, py, z, ppu = camera_project(cam, spot)
                if z >= cam[16] and radius > 0.0:
                    ray = vec3.normalized(spot - ti.Vector([cam[0], cam[1], cam[2]]), 0.0)
                    squash = ti.max(ti.abs(ray[1]), 0.05)
                    sx = ti.max(radius * ppu / 2.0, 0.5)
                    sy = ti.max(sx * squash, 0.5)
                    peak = strength * area / (radius * radius)
                    reach_x = ti.min(ti.cast(ti.ceil(2.5 * sx), ti.i32), 64)
                    reach_y = ti.min(ti.cast(ti.ceil(2.5 * sy), ti.i32), 64)
                    ci, cj = ti.cast(ti.floor(px), ti.i32), ti.cast(ti.floor(py), ti.i32)
                    for di, dj in ti.ndrange((-reach_x, reach_x + 1), (-reach_y, reach_y + 1)):
                        i, j = ci + di, cj + dj
                        if 0 <= i < self.width and 0 <= j < self.height:
                            dx, dy = (i + 0.5 - px) / sx, (j + 0.5 - py) / sy
                            self.occlusion[i, j] += peak * ti.exp(-0.5 * (dx * dx + dy * dy))

    @ti.kernel
    def shade(
        self,
        hdr: ti.template(),
        depth: ti.template(),
        traced: ti.types.ndarray(dtype=ti.f32, ndim=3),
        reflection: ti.template(),
        reflects: ti.template(),
        shadowed: ti.template(),
    ):
        """This frame's floor into hdr and depth where it is nearer than what is there: constant -
        keyed (1 - exp(-occlusion)) (the lit floor, less what its shadows take), plus (reflects) its
        reflectance times the reflection buffer interpolated bilinearly (drawn at 1/16 of the energy
        scale onto texels of 4 x 4 pixels, so the energy is kept); the occlusion is cleared for the
        next frame. It reads and writes as little as it can a pixel: the pass is memory-bound."""
        for i, j in hdr:
            z = traced[floor_trace.DEPTH, i, j]
            occlusion = 0.0
            if ti.static(shadowed):
                occlusion = self.occlusion[i, j]
                if occlusion > 0.0:
                    self.occlusion[i, j] = 0.0
            if z < depth[i, j]:
                colour = _vector(traced, floor_trace.CONSTANT, i, j)
                if occlusion > 0.0:  # most of a floor is unshadowed: its lit colour is all it reads
                    colour -= _vector(traced, floor_trace.KEYED, i, j) * (1.0 - ti.exp(-occlusion))
                if ti.static(reflects):
                    r = traced[floor_trace.REFLECTANCE, i, j]
                    if r > 0.0:
                        colour += r * upsampled(reflection, i, j, REFLECTION_SHRINK)
                hdr[i, j] = colour
                depth[i, j] = z


__all__ = ["Floor", "FloorRaster", "floor_raster"]
