"""The skyline's trace as a kernel, for a camera that moves: each frame then traces it again, and a
parallel kernel does it several times faster than NumPy. Under a still camera a trace runs in NumPy
(render.skyline.trace), which compiles nothing, and so does the first trace under a moving one
(render.CameraPath.moves); this kernel traces the frames after it (Skyline.backdrop). The model is
render.skyline's; both give the same change to the background to float rounding (a test compares them).
"""

import taichi as ti

from fx import vec3
from fx.rng import hash_u32
from render.raster import background_at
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


@ti.kernel
def retrace(
    change: ti.types.ndarray(dtype=ti.math.vec3, ndim=2),
    background: ti.types.ndarray(),
    cam: ti.types.ndarray(),
    v: ti.types.ndarray(),
    seed: ti.i32,
    j0: ti.i32,
    j1: ti.i32,
):
    """render.skyline.trace's change again, in place, for rows j0 to j1: the background there, the skyline
    traced onto it, less the background."""
    _backdrop(change, background, j0, j1, 0)
    _skyline(change, cam, v, seed, j0, j1)
    _backdrop(change, background, j0, j1, 1)


@ti.func
def _backdrop(field: ti.template(), background: ti.template(), j0, j1, subtract):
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
    toward = vec3.dot(direction, axis)
    haze = _vec(v, 16)
    flat = ti.sqrt(direction[0] * direction[0] + direction[2] * direction[2])
    elevation = direction[1] / ti.max(flat, 1e-6)  # tan of the ray's elevation
    out = sky + haze * ti.exp(-ti.max(elevation, 0.0) / v[19])
    hit = 0
    if toward > 1e-6 and height > 0.0:
        for k in range(rows):
            if hit == 0:
                t = (v[0] * (1.0 + ROW_STEP * k) - vec3.dot(origin, axis)) / toward
                p = origin + t * direction
                row_height = height * (1.0 + ROW_HEIGHT * k)
                fog = ROW_HAZE * k
                wall = _vec(v, 8) * (1.0 - fog) + haze * fog
                y = p[1] - ground
                if t > 0.0 and y < 0.0:  # the ground in front of the row, under the glow's reflection
                    hit = 1
                    out = wall + GROUND_GLOW * haze * ti.exp(elevation / v[19])
                elif t > 0.0 and y < TALLEST * row_height:
                    s = vec3.dot(p, along) / width + 0.37 * k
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


@ti.func
def _skyline(hdr: ti.template(), cam: ti.template(), v: ti.template(), seed, j0, j1):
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
            toward = vec3.dot(top, axis)
            kind = SKY
            if toward > 1e-6 and v[4] > 0.0:
                t = (v[0] - vec3.dot(top_origin, axis)) / toward
                if t > 0.0 and top_origin[1] + t * top[1] < v[7]:
                    kind = GROUND
                elif t > 0.0:
                    for k in range(ti.cast(v[6], ti.i32)):
                        t = (v[0] * (1.0 + ROW_STEP * k) - vec3.dot(top_origin, axis)) / toward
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
