"""render.Skyline: a distant city's silhouette against a glowing horizon, an opaque backdrop layer
traced per pixel (parameters). It is a backdrop: it is traced onto the background gradient, once for
a camera, its numbers and the background (in NumPy; a moving camera's traces with a kernel, in
render.skyline_retrace), and what it changes there is added by each frame's clear (a view holds at
most one).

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

from fx import validate
from fx.errors import ParameterError
from fx.rng import hash_u32_np
from render.camera import through_pixels
from render.raster import background_mix
from render.skyline_shape import (
    BAND,
    COLUMN,
    COOL_WINDOW,
    FLOOR,
    GROUND,
    GROUND_GLOW,
    HAZE_REACH,
    MAX_ROWS,
    PANE,
    ROW_HAZE,
    ROW_HEIGHT,
    ROW_STEP,
    SKY,
    SPIRE,
    TALLEST,
)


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
        """The trace's numbers: distance, axis (3), height, width, rows, ground, color (3),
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
        """What the skyline changes in the background, a (W, H, 3) float32 array indexed [i, j] like
        the HDR buffer, which the frame's clear adds: traced once for a camera, these numbers and this
        background, and kept (a still camera's city does not change). Traced in NumPy, or, under a
        moving camera (which traces every frame), with render.skyline_retrace's kernel into the same
        array once it is there."""
        values = self.values()
        key = (cam.tobytes(), values.tobytes(), self.seed, raster.background.tobytes())
        kept = raster.extras.get("skyline")  # (key, change)
        if kept is not None and kept[0] == key:
            return kept[1]
        if raster.camera_moves and kept is not None:
            from render import skyline_retrace  # here: a still camera never loads its kernel

            j0, j1 = _rows(self, cam, raster.width, raster.height)
            seed = self.seed & 0x7FFFFFFF
            skyline_retrace.retrace(kept[1], raster.background, cam, values, seed, j0, max(j1, j0))
            change = kept[1]
        else:
            change = trace(self, cam, raster.background, raster.width, raster.height)
        raster.extras["skyline"] = (key, change)
        return change

    def draw(self, raster, cam, scale: float, fps: float) -> None:
        """Nothing more: the frame's clear has added the backdrop (see backdrop)."""


F32 = np.float32


def _dot(a: np.ndarray, b) -> np.ndarray:
    """Row-wise a . b of (..., 3) vectors, summed in x, y, z order (as Taichi sums a dot product)."""
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]


def _rays(cam: np.ndarray, x: np.ndarray, y: np.ndarray):
    """The camera rays through pixel positions (x, y) (arrays of one shape): (origins, directions),
    (n, 3) each, from the packed camera (directions not normalised: the planes' crossings and the
    elevation do not need it). Made as (3, n) and handed out transposed: NumPy's loops run along n."""
    if cam[15] == 0.0:
        direction = np.stack(through_pixels(cam, x, y, cam[9:12])).T
        return np.broadcast_to(cam[0:3], direction.shape), direction
    origin = np.stack(through_pixels(cam, x, y, cam[0:3])).T
    return origin, np.broadcast_to(cam[9:12], origin.shape)


def _elevation(direction: np.ndarray) -> np.ndarray:
    """tan of the rays' elevation."""
    flat = np.sqrt(direction[:, 0] * direction[:, 0] + direction[:, 2] * direction[:, 2])
    return direction[:, 1] / np.maximum(flat, F32(1e-6))


def _byte(h: np.ndarray, k: int) -> np.ndarray:
    """Byte k of the 32-bit hashes h as numbers in [0, 1)."""
    return ((h >> np.uint32(8 * k)) & np.uint32(255)).astype(F32) * F32(1.0 / 256.0)


def _samples(v: np.ndarray, seed: int, origin: np.ndarray, direction: np.ndarray, sky: np.ndarray) -> np.ndarray:
    """The colours along rays (n, 3): the nearest row's building, window or ground each meets, else
    the sky (its pixel's background) with the horizon's glow."""
    axis, haze, colour = v[1:4], v[16:19], v[8:11]
    along = np.array([-axis[2], 0.0, axis[0]], F32)  # axis x up: the horizontal direction along the planes
    height, width, ground = v[4], v[5], v[7]
    elevation = _elevation(direction)
    out = sky + haze * np.exp(-np.maximum(elevation, F32(0.0)) / v[19])[:, None]
    toward = _dot(direction, axis)
    open_ = np.flatnonzero(toward > F32(1e-6)) if height > 0.0 else np.empty(0, np.int64)  # rays not yet hit
    for k in range(int(v[6])):
        o, d = origin[open_], direction[open_]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (v[0] * F32(1.0 + ROW_STEP * k) - _dot(o, axis)) / toward[open_]
        p = o + t[:, None] * d
        row_height = height * F32(1.0 + ROW_HEIGHT * k)
        fog = F32(ROW_HAZE * k)
        wall = colour * (F32(1.0) - fog) + haze * fog
        y = p[:, 1] - ground
        floor_hit = (t > 0.0) & (y < 0.0)  # the ground in front of the row, under the glow's reflection
        rays = open_[floor_hit]
        out[rays] = wall + F32(GROUND_GLOW) * haze * np.exp(elevation[rays] / v[19])[:, None]
        near = np.flatnonzero(~floor_hit & (t > 0.0) & (y < F32(TALLEST) * row_height))
        p, y = p[near], y[near]
        s = _dot(p, along) / width + F32(0.37 * k)
        cell = np.floor(s)
        key = cell.astype(np.int64) * MAX_ROWS + k
        h = hash_u32_np(seed, key, 1)  # the building's four numbers, a byte each
        half = F32(0.5) * (F32(0.55) + F32(0.4) * _byte(h, 0))
        local = (s - cell - half - (F32(1.0) - F32(2.0) * half) * _byte(h, 2)) * width  # m from its axis
        top = row_height * (F32(0.35) + F32(1.3) * _byte(h, 1) ** 2)
        building = (np.abs(local) < half * width) & (y < top)
        spire = ~building & (_byte(h, 3) * F32(8.0) % F32(1.0) < F32(SPIRE[0])) & (np.abs(local) < F32(0.5 * SPIRE[2]))
        spire &= y < top * F32(1.0 + SPIRE[1])
        hit = building | spire
        out[open_[near[hit]]] = wall
        # the lit windows of the buildings hit
        b = np.flatnonzero(building)
        fx_, fy_ = (local[b] + half[b] * width) / F32(COLUMN), y[b] / F32(FLOOR)
        inside = (fx_ - np.floor(fx_) < F32(PANE[0] / COLUMN)) & (fy_ - np.floor(fy_) < F32(PANE[1] / FLOOR))
        inside &= (y[b] < top[b] - F32(0.5 * FLOOR)) & (local[b] + half[b] * width > F32(0.6))
        b, fx_, fy_ = b[inside], fx_[inside], fy_[inside]
        pane = np.floor(fx_).astype(np.int64) * 4096 + np.floor(fy_).astype(np.int64)
        w = hash_u32_np(seed, key[b] * 65536 + pane, 5)  # the pane's: lit, shade, cool
        lit = _byte(w, 0) < v[11] * F32(2.0) * _byte(h[b], 3)  # some buildings busy, some asleep
        b, w = b[lit], w[lit]
        light = np.where((_byte(w, 2) < F32(1.0 / 3.0))[:, None], np.array(COOL_WINDOW, F32), v[12:15])
        out[open_[near[b]]] = wall + light * v[15] * (F32(0.4) + F32(0.6) * _byte(w, 1))[:, None] * (F32(1.0) - fog)
        open_ = np.delete(open_, np.concatenate([np.flatnonzero(floor_hit), near[hit]]))
    return out


def trace(skyline: Skyline, camera_packed: np.ndarray, background: np.ndarray, width: int, height: int) -> np.ndarray:
    """What the skyline changes in the background gradient of a width x height frame: (W, H, 3)
    float32, [i, j] with j up, zero outside the rows it may reach (_rows). In the skyline's band a
    pixel is the mean of 2 samples on its diagonal; on the ground or in the glow, its centre's
    (see the module docstring)."""
    change = np.zeros((width, height, 3), F32)
    j0, j1 = _rows(skyline, camera_packed, width, height)
    if j1 <= j0:
        return change
    cam, v = np.asarray(camera_packed, F32), skyline.values()
    seed = skyline.seed & 0x7FFFFFFF
    i, j = (a.ravel().astype(F32) for a in np.meshgrid(np.arange(width), np.arange(j0, j1), indexing="ij"))
    u = (j + F32(0.5)) / F32(height)
    gradient = np.stack(background_mix(np.asarray(background, F32), u)).T  # (3, n) made, (n, 3) handed on
    origin, direction = _rays(cam, i + F32(0.5), j + F32(0.5))
    # what each pixel's top edge sees: the ground, the sky above every building, or the band between
    up = F32(0.5) / cam[12] * cam[6:9]
    top_origin, top = (origin, direction + up) if cam[15] == 0.0 else (origin + up, direction)
    axis = v[1:4]
    toward = _dot(top, axis)
    kind = np.full(len(i), SKY, np.int8)
    if v[4] > 0.0:
        facing = toward > F32(1e-6)
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (v[0] - _dot(top_origin, axis)) / toward
            kind[facing & (t > 0.0) & (top_origin[:, 1] + t * top[:, 1] < v[7])] = GROUND
            for k in range(int(v[6])):
                t_k = (v[0] * F32(1.0 + ROW_STEP * k) - _dot(top_origin, axis)) / toward
                reach = v[7] + F32(TALLEST) * v[4] * F32(1.0 + ROW_HEIGHT * k)
                kind[facing & (t > 0.0) & (kind != GROUND) & (top_origin[:, 1] + t_k * top[:, 1] < reach)] = BAND
    elevation = _elevation(direction)
    hdr = gradient.copy()
    band = np.flatnonzero(kind == BAND)
    total = np.zeros((len(band), 3), F32)
    for s in range(2):  # two samples on the pixel's diagonal
        o, d = _rays(cam, i[band] + F32(0.25 + 0.5 * s), j[band] + F32(0.25 + 0.5 * s))
        total += _samples(v, seed, o, d, gradient[band])
    hdr[band] = F32(0.5) * total
    on_ground = kind == GROUND
    hdr[on_ground] = (
        v[8:11] + F32(GROUND_GLOW) * v[16:19] * np.exp(np.minimum(elevation[on_ground], F32(0.0)) / v[19])[:, None]
    )
    glow = (kind == SKY) & (elevation < F32(HAZE_REACH) * v[19])
    hdr[glow] += v[16:19] * np.exp(-np.maximum(elevation[glow], F32(0.0)) / v[19])[:, None]
    change[:, j0:j1] = (hdr - gradient).reshape(width, j1 - j0, 3)
    return change


def _rows(skyline: Skyline, camera_packed: np.ndarray, width: int, height: int) -> tuple:
    """The pixel rows (j0, j1) the skyline may change: those whose rays, at five columns across
    the frame, dip below the glow's reach or the tallest building (all rows for an orthographic
    camera); a row more each side."""
    cam = camera_packed.astype(float)
    if cam[15] != 0.0:
        return 0, height
    columns = np.linspace(0.5, width - 0.5, 5)
    rows = np.arange(height) + 0.5
    d = through_pixels(cam, columns[None, :], rows[:, None], cam[9:12])
    tan = d[1] / np.maximum(np.hypot(d[0], d[2]), 1e-9)
    nearest = skyline.distance - float(np.dot(cam[0:3], skyline.axis))
    reach = HAZE_REACH * skyline.haze_height if max(skyline.haze) > 0.0 else -np.inf
    if skyline.height > 0.0 and nearest > 0.0:
        reach = max(reach, (skyline.ground + TALLEST * skyline.height * (1 + ROW_HEIGHT * 3) - cam[1]) / nearest)
    touched = np.nonzero((tan < reach).any(axis=1))[0]
    if not len(touched):
        return 0, 0
    return max(int(touched[0]) - 1, 0), min(int(touched[-1]) + 2, height)
