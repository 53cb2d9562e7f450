"""render.Skyline: a distant city's silhouette against a glowing horizon, an opaque backdrop layer
traced per pixel (parameters; one kernel, its numbers run-time values). It is a backdrop: it is
traced onto the background gradient, once for a camera, its numbers and the background, and
what it changes there is added by each frame's clear (a view holds at most one).

Each pixel's camera ray (unprojected from the packed camera, pinhole or orthographic) is traced
against `rows` vertical backdrop planes, nearest first: row k is the plane p . a = D_k with a
the horizontal unit `axis` from the world origin towards the city and D_k = distance (1 + 0.7 k).
Along a plane, s = p . (a x up) m is cut into cells of `width` m (row k's shifted by 0.37 k cells);
cell c holds one building, drawn with h1 ... h4 in [0, 1), the bytes of a hash of (seed, c, row):

    width    w = width (0.55 + 0.4 h1), centred at a hashed place in its cell (gaps show what is behind)
    height   H = height (1 + 0.4 k) (0.35 + 1.3 h2^2)   (a few towers over many low blocks)
    spire    one building in eight (8 h4 mod 1 < 1/8) carries a mast of 0.12 H, 0.6 m wide

standing on y = ground. A ray below a building's top (or below the ground before the plane: the
city's streets) takes the row's colour: `color`, mixed towards the horizon's haze colour by
0.35 k (the farther rows paler, aerial perspective); the ground, the row's colour plus 0.35 haze
exp(tan e / haze_height) (e < 0: the glow off the haze). Windows: floors of 3.2 m and columns of
2.6 m, each a 1.5 x 1.4 m pane lit with probability 2 h4 `windows` (so some buildings are busy and
some asleep; the bytes of the pane's hash decide), warm
`window_color` or, one in three, a cool white, times window_brightness (0.4 + 0.6 h) and
(1 - 0.35 k). Above the silhouettes the sky keeps its colour plus the horizon's glow (city light
scattered in the haze), haze exp(-max(tan e, 0) / haze_height), e the ray's elevation.
A pixel in the skyline's band is the mean of 2 samples on its diagonal (softened edges and
windows); one whose top edge meets the ground, or passes above every row's tallest building,
is the ground or the glow at its centre (nothing is drawn where the glow has faded below 1e-3 of
its colour at the horizon, and only the rows of pixels it may reach are visited).
"""

import dataclasses

import numpy as np
import taichi as ti

from fx import validate
from fx.errors import ParameterError
from fx.rng import hash_u32
from render.raster import background_at

FLOOR, COLUMN = 3.2, 2.6  # m, the window grid
PANE = (1.5, 1.4)  # m, a window's width and height
ROW_STEP, ROW_HEIGHT, ROW_HAZE = 0.7, 0.4, 0.35  # per row farther: distance, height and haze growth
SPIRE = (0.125, 0.12, 0.6)  # the chance of a mast, its height (of the building's) and width (m)
COOL_WINDOW = (0.75, 0.85, 1.0)
MAX_ROWS = 4
GROUND_GLOW = 0.35  # the glow's share the ground below the horizon shows (its light off the haze)
SKY, GROUND, BAND = 0, 1, 2  # what a pixel's top edge sees
HAZE_REACH = 7.0  # the glow is drawn up to this many haze_heights (it is then below 1e-3 of its colour)
TALLEST = 1.65  # the tallest building (mast included) as a multiple of its row's height


@dataclasses.dataclass(frozen=True)
class Skyline:
    """A distant city skyline (parameters; see the module docstring for the model).

    distance: m > 0, the nearest row's distance from the origin along `axis` (horizontal, away
    from the camera). height: m >= 0, the mean building height (0: no buildings, only the haze).
    width: m > 0, a building's cell. rows: 1 to 4. ground: m, the city's base height.
    color: linear RGB of the silhouettes; windows: the fraction lit, in [0, 1]; window_color,
    window_brightness (>= 0): their light. haze: linear RGB of the glow at the horizon (0: none);
    haze_height: > 0, its e-folding in tan(elevation). seed: the city's hashes.
    """

    distance: float = 300.0
    axis: tuple = (0.0, 0.0, -1.0)
    height: float = 30.0
    width: float = 14.0
    rows: int = 2
    ground: float = 0.0
    color: tuple = (0.002, 0.002, 0.003)
    windows: float = 0.1
    window_color: tuple = (1.0, 0.7, 0.38)
    window_brightness: float = 0.25
    haze: tuple = (0.03, 0.018, 0.012)
    haze_height: float = 0.06
    seed: int = 0
    group = "backdrop"  # drawn onto the background, before the opaque layers: it keeps no depth

    def __post_init__(self):
        validate.scalar("distance", self.distance, low=0.0, low_open=True)
        axis = np.asarray(validate.vector3("axis", self.axis), dtype=float)
        axis[1] = 0.0
        if np.linalg.norm(axis) < 1e-9:
            raise ParameterError(f"axis={self.axis!r} is not allowed; use a horizontal direction such as (0, 0, -1)")
        object.__setattr__(self, "axis", tuple((axis / np.linalg.norm(axis)).tolist()))
        validate.scalar("height", self.height, low=0.0)
        validate.scalar("width", self.width, low=0.0, low_open=True)
        validate.integer("rows", self.rows, low=1, high=MAX_ROWS)
        validate.scalar("ground", self.ground)
        for name in ("color", "window_color", "haze"):
            object.__setattr__(self, name, validate.rgb(name, getattr(self, name)))
        validate.scalar("windows", self.windows, low=0.0, high=1.0)
        validate.scalar("window_brightness", self.window_brightness, low=0.0)
        validate.scalar("haze_height", self.haze_height, low=0.0, low_open=True)
        validate.seed("seed", self.seed)

    def values(self) -> np.ndarray:
        """The kernel's numbers: distance, axis (3), height, width, rows, ground, color (3),
        windows, window_color (3), window_brightness, haze (3), haze_height."""
        return np.asarray(
            [
                self.distance,
                *self.axis,
                self.height,
                self.width,
                self.rows,
                self.ground,
                *self.color,
                self.windows,
                *self.window_color,
                self.window_brightness,
                *self.haze,
                self.haze_height,
            ],
            dtype=np.float32,
        )

    def backdrop(self, raster, cam):
        """The field of what the skyline changes in the background, which the frame's clear adds:
        traced once for a camera, these numbers and this background, and kept (a still camera's
        city does not change)."""
        if "skyline" not in raster.extras:
            raster.extras["skyline"] = SkylineTrace(raster.width, raster.height)
        trace = raster.extras["skyline"]
        values = self.values()
        key = (cam.tobytes(), values.tobytes(), self.seed, raster.background.tobytes())
        if key != trace.key:
            j0, j1 = _rows(self, cam, raster.width, raster.height)
            j1 = max(j1, j0)  # none: launched all the same (compiled once)
            _backdrop(trace.change, raster.background, j0, j1, 0)
            _skyline(trace.change, cam, values, self.seed & 0x7FFFFFFF, j0, j1)
            _backdrop(trace.change, raster.background, j0, j1, 1)
            trace.key = key
        return trace.change

    def draw(self, raster, cam, scale: float, fps: float) -> None:
        """Nothing more: the frame's clear has added the backdrop (see backdrop)."""


class SkylineTrace:
    """What a Skyline changes in the background of a frame of one size (state)."""

    def __init__(self, width: int, height: int):
        self.change = ti.Vector.field(3, ti.f32, (width, height))
        self.key = None


@ti.kernel
def _backdrop(field: ti.template(), background: ti.types.ndarray(), j0: ti.i32, j1: ti.i32, subtract: ti.i32):
    """Rows j0 to j1 of field: the background's vertical gradient (as Raster.clear fills it), the
    other rows 0; or, with subtract, what is there less it on rows j0 to j1."""
    for i, j in field:
        gradient = background_at(background, j, field.shape[1])
        if j0 <= j < j1:
            if subtract:
                field[i, j] -= gradient
            else:
                field[i, j] = gradient
        elif not subtract:
            field[i, j] = ti.Vector([0.0, 0.0, 0.0])


@ti.func
def _ray(cam: ti.template(), x, y):
    """The camera ray through pixel position (x, y): (origin, direction), from the packed camera (the
    direction is not normalised: the planes' crossings and the elevation do not need it)."""
    right = ti.Vector([cam[3], cam[4], cam[5]])
    up = ti.Vector([cam[6], cam[7], cam[8]])
    forward = ti.Vector([cam[9], cam[10], cam[11]])
    a, b = (x - cam[13]) / cam[12], (y - cam[14]) / cam[12]
    origin = ti.Vector([cam[0], cam[1], cam[2]])
    direction = forward
    if cam[15] == 0.0:
        direction = forward + a * right + b * up
    else:
        origin += a * right + b * up
    return origin, direction


@ti.func
def _vec(v: ti.template(), at):
    return ti.Vector([v[at], v[at + 1], v[at + 2]])


@ti.func
def _byte(h, k):
    """Byte k of the 32-bit hash h as a number in [0, 1)."""
    return ti.cast((h >> ti.u32(8 * k)) & ti.u32(255), ti.f32) * (1.0 / 256.0)


@ti.func
def _sample(v: ti.template(), seed, origin, direction, sky):
    """The colour along one ray: the nearest row's building, window or ground it meets, else the
    sky (the pixel's background) with the horizon's glow."""
    axis = ti.Vector([v[1], v[2], v[3]])
    along = ti.Vector([-axis[2], 0.0, axis[0]])  # axis x up: the horizontal direction along the planes
    height, width, rows, ground = v[4], v[5], ti.cast(v[6], ti.i32), v[7]
    toward = direction.dot(axis)
    haze = _vec(v, 16)
    flat = ti.sqrt(direction[0] * direction[0] + direction[2] * direction[2])
    elevation = direction[1] / ti.max(flat, 1e-6)  # tan of the ray's elevation
    out = sky + haze * ti.exp(-ti.max(elevation, 0.0) / v[19])
    hit = 0
    if toward > 1e-6 and height > 0.0:
        for k in range(rows):
            if hit == 0:
                t = (v[0] * (1.0 + ROW_STEP * k) - origin.dot(axis)) / toward
                p = origin + t * direction
                row_height = height * (1.0 + ROW_HEIGHT * k)
                fog = ROW_HAZE * k
                wall = _vec(v, 8) * (1.0 - fog) + haze * fog
                y = p[1] - ground
                if t > 0.0 and y < 0.0:  # the ground in front of the row, under the glow's reflection
                    hit = 1
                    out = wall + GROUND_GLOW * haze * ti.exp(elevation / v[19])
                elif t > 0.0 and y < TALLEST * row_height:
                    s = p.dot(along) / width + 0.37 * k
                    cell = ti.floor(s)
                    key = ti.cast(cell, ti.i64) * MAX_ROWS + k
                    h = hash_u32(seed, key, 1)  # the building's four numbers, a byte each
                    half = 0.5 * (0.55 + 0.4 * _byte(h, 0))
                    local = (s - cell - half - (1.0 - 2.0 * half) * _byte(h, 2)) * width  # m from its axis
                    top = row_height * (0.35 + 1.3 * _byte(h, 1) ** 2)
                    if ti.abs(local) < half * width and y < top:
                        hit = 1
                        out = wall
                        fx, fy = (local + half * width) / COLUMN, y / FLOOR
                        inside = fx - ti.floor(fx) < PANE[0] / COLUMN and fy - ti.floor(fy) < PANE[1] / FLOOR
                        if inside and y < top - 0.5 * FLOOR and local + half * width > 0.6:
                            pane = ti.cast(ti.floor(fx), ti.i64) * 4096 + ti.cast(ti.floor(fy), ti.i64)
                            w = hash_u32(seed, key * 65536 + pane, 5)  # the pane's: lit, shade, cool
                            if _byte(w, 0) < v[11] * 2.0 * _byte(h, 3):  # some buildings busy, some asleep
                                light = _vec(v, 12)
                                if _byte(w, 2) < 1.0 / 3.0:
                                    light = ti.Vector(COOL_WINDOW)
                                out = wall + light * v[15] * (0.4 + 0.6 * _byte(w, 1)) * (1.0 - fog)
                    elif _byte(h, 3) * 8.0 % 1.0 < SPIRE[0] and ti.abs(local) < 0.5 * SPIRE[2]:
                        if y < top * (1.0 + SPIRE[1]):
                            hit = 1
                            out = wall
    return out


@ti.kernel
def _skyline(hdr: ti.template(), cam: ti.types.ndarray(), v: ti.types.ndarray(), seed: ti.i32, j0: ti.i32, j1: ti.i32):
    """Pixel rows j0 to j1 (those the glow or a building may reach): the ground or the glow, or in
    the skyline's band, the mean of 2 samples (see the module docstring)."""
    for i in range(hdr.shape[0]):  # a column a thread: every thread gets its share of the band
        for j in range(j0, j1):
            origin, direction = _ray(cam, i + 0.5, j + 0.5)
            # the pixel's top edge: below the ground, above every building or in between (the band)
            up = (0.5 / cam[12]) * ti.Vector([cam[6], cam[7], cam[8]])
            top_origin, top = origin, direction + up
            if cam[15] != 0.0:
                top_origin, top = origin + up, direction
            axis = ti.Vector([v[1], v[2], v[3]])
            toward = top.dot(axis)
            kind = SKY
            if toward > 1e-6 and v[4] > 0.0:
                t = (v[0] - top_origin.dot(axis)) / toward
                if t > 0.0 and top_origin[1] + t * top[1] < v[7]:
                    kind = GROUND
                elif t > 0.0:
                    for k in range(ti.cast(v[6], ti.i32)):
                        t = (v[0] * (1.0 + ROW_STEP * k) - top_origin.dot(axis)) / toward
                        if top_origin[1] + t * top[1] < v[7] + TALLEST * v[4] * (1.0 + ROW_HEIGHT * k):
                            kind = BAND
            flat = ti.sqrt(direction[0] * direction[0] + direction[2] * direction[2])
            elevation = direction[1] / ti.max(flat, 1e-6)  # tan of the ray's elevation
            if kind == BAND:
                sky = hdr[i, j]
                total = ti.Vector([0.0, 0.0, 0.0])
                for s in range(2):  # two samples on the pixel's diagonal
                    origin, direction = _ray(cam, i + 0.25 + 0.5 * s, j + 0.25 + 0.5 * s)
                    total += _sample(v, seed, origin, direction, sky)
                hdr[i, j] = 0.5 * total
            elif kind == GROUND:
                hdr[i, j] = _vec(v, 8) + GROUND_GLOW * _vec(v, 16) * ti.exp(ti.min(elevation, 0.0) / v[19])
            elif elevation < HAZE_REACH * v[19]:
                hdr[i, j] += _vec(v, 16) * ti.exp(-ti.max(elevation, 0.0) / v[19])


def _rows(skyline: Skyline, camera_packed: np.ndarray, width: int, height: int) -> tuple:
    """The pixel rows (j0, j1) the skyline may change: those whose rays, at five columns across
    the frame, dip below the glow's reach or the tallest building (all rows for an orthographic
    camera); a row more each side."""
    cam = camera_packed.astype(float)
    if cam[15] != 0.0:
        return 0, height
    columns = np.linspace(0.5, width - 0.5, 5)
    rows = np.arange(height) + 0.5
    a = (columns[None, :] - cam[13]) / cam[12]
    b = (rows[:, None] - cam[14]) / cam[12]
    d = cam[9:12] + a[..., None] * cam[3:6] + b[..., None] * cam[6:9]
    tan = d[..., 1] / np.maximum(np.hypot(d[..., 0], d[..., 2]), 1e-9)
    nearest = skyline.distance - float(np.dot(cam[0:3], skyline.axis))
    reach = HAZE_REACH * skyline.haze_height if max(skyline.haze) > 0.0 else -np.inf
    if skyline.height > 0.0 and nearest > 0.0:
        reach = max(reach, (skyline.ground + TALLEST * skyline.height * (1 + ROW_HEIGHT * 3) - cam[1]) / nearest)
    touched = np.nonzero((tan < reach).any(axis=1))[0]
    if not len(touched):
        return 0, 0
    return max(int(touched[0]) - 1, 0), min(int(touched[-1]) + 2, height)
