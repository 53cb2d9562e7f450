"""The floor's trace as a kernel, for a camera that moves: each frame then traces the floor again, and a
parallel kernel does it several times faster than NumPy (wet boards with lamps at 512 x 384: about 17 ms
against 70 ms). Under a still camera, the common case, a trace runs in NumPy (render.floor_trace), which
compiles nothing, and so does the first trace under a moving one (render.CameraPath.moves); this kernel
traces the frames after it (FloorRaster.trace_if_changed). The model is render.floor's; both write the same
planes and agree to float rounding (a test compares them).
"""

import math

import taichi as ti

from fx import vec3
from render.floor_trace import (
    AMBIENT,
    COLOR,
    CONSTANT,
    CONTRAST,
    DEPTH,
    F0_WATER,
    FADE,
    GLOSS,
    GRAIN,
    HEIGHT,
    KEY,
    KEYED,
    LAMP_AT,
    LAMP_COLOR,
    LAMP_COUNT,
    LAMP_POWER,
    LIGHT,
    LINE,
    PATTERN,
    PUDDLE_SIZE,
    PUDDLES,
    REFLECTANCE,
    SPACING,
    STREAK,
    WET,
)
from render.raster import FAR, background_at, pixel_ray


@ti.func
def _hash2(i, j, salt):
    """A float in [0, 1) from two integers (a deterministic lattice hash)."""
    h = ti.cast(i, ti.u32) * ti.u32(0x8DA6B343) ^ ti.cast(j, ti.u32) * ti.u32(0xD8163841) ^ ti.u32(salt)
    h = (h ^ (h >> ti.u32(13))) * ti.u32(0x5BD1E995)
    h = h ^ (h >> ti.u32(15))
    return ti.cast(h >> ti.u32(8), ti.f32) / 16777216.0


@ti.func
def _value_noise(x, y, salt):
    """Smooth value noise in [0, 1) at (x, y) (lattice spacing 1)."""
    i, j = ti.floor(x), ti.floor(y)
    fx, fy = x - i, y - j
    ux, uy = fx * fx * (3.0 - 2.0 * fx), fy * fy * (3.0 - 2.0 * fy)
    a, b = ti.cast(i, ti.i32), ti.cast(j, ti.i32)
    n00, n10 = _hash2(a, b, salt), _hash2(a + 1, b, salt)
    n01, n11 = _hash2(a, b + 1, salt), _hash2(a + 1, b + 1, salt)
    return (n00 * (1 - ux) + n10 * ux) * (1 - uy) + (n01 * (1 - ux) + n11 * ux) * uy


@ti.func
def _band(u, width, footprint):
    """Coverage of lines `width` wide centred on the integers of u, box-filtered over `footprint`
    (all in periods): the overlap of the pixel's box with the nearest line, over the box."""
    d = ti.abs(u - ti.round(u))
    w = ti.max(footprint, 1e-6)
    overlap = ti.min(d + w / 2, width / 2) - ti.max(d - w / 2, -width / 2)
    return ti.min(ti.max(overlap, 0.0) / w, 1.0)


@ti.func
def _albedo(values: ti.template(), x, z, footprint):
    """The pattern's albedo factor at floor point (x, z) for a pixel footprint (m)."""
    pattern, spacing, contrast = values[PATTERN], values[SPACING], values[CONTRAST]
    line, grain = values[LINE], values[GRAIN]
    u, v = x / spacing, z / spacing
    f = footprint / spacing
    fade = ti.min(ti.max(1.5 - f * 2.0, 0.0), 1.0)  # a period under two footprints fades to its mean
    tone = 1.0
    if pattern == 1.0:  # grid
        cover = ti.max(_band(u, line / spacing, f), _band(v, line / spacing, f))
        tone = 1.0 - contrast * cover
    elif pattern == 2.0:  # tiles: a checker plus grout
        parity = (ti.cast(ti.floor(u), ti.i32) + ti.cast(ti.floor(v), ti.i32)) & 1
        check = 1.0 + contrast * (0.5 - parity) * fade
        cover = ti.max(_band(u, line / spacing, f), _band(v, line / spacing, f))
        tone = check * (1.0 - 0.8 * cover)
    elif pattern == 3.0:  # boards along z: each plank its tone, with grain along it
        plank = ti.floor(u)
        tone_plank = 1.0 + contrast * (_hash2(ti.cast(plank, ti.i32), 7, 11) - 0.5) * fade
        streak_fade = ti.min(ti.max(1.5 - f * 16.0, 0.0), 1.0)  # the grain is 8 times finer than a plank
        streak = _value_noise(u * 8.0, v * 0.7 + plank * 3.1, 23) - 0.5
        gap = _band(u, line / spacing, f)
        tone = (tone_plank + contrast * 0.8 * streak * streak_fade) * (1.0 - 0.7 * gap)
    if grain > 0.0:
        tone *= 1.0 + grain * (_value_noise(x * 3.0, z * 3.0, 5) - 0.5) * 2.0 * fade
    return tone


@ti.func
def _lamplight(values: ti.template(), p, d, albedo, reflect):
    """The lamps' light off floor point p seen along d: diffuse, and mirrored in the glossy lobe
    (see render.floor's docstring)."""
    colour = ti.Vector([values[LAMP_COLOR], values[LAMP_COLOR + 1], values[LAMP_COLOR + 2]])
    power, gloss = values[LAMP_POWER], values[GLOSS]
    mirrored = ti.Vector([d[0], -d[1], d[2]])
    total = ti.Vector([0.0, 0.0, 0.0])
    for k in range(ti.cast(values[LAMP_COUNT], ti.i32)):
        at = LAMP_AT + 3 * k
        q = ti.Vector([values[at], values[at + 1], values[at + 2]]) - p
        d2 = ti.max(vec3.dot(q, q), 1e-6)
        towards = q / ti.sqrt(d2)
        # the angles between the mirrored ray and the lamp, across and up: the lobe is STREAK
        # times longer up (a wet road's rough film smears a light's mirror image towards the eye)
        across = ti.atan2(
            mirrored[0] * towards[2] - mirrored[2] * towards[0], mirrored[0] * towards[0] + mirrored[2] * towards[2]
        )
        up = (towards[1] - mirrored[1]) / STREAK
        lobe = gloss / (2.0 * math.pi * STREAK) * ti.exp(-0.5 * gloss * (across * across + up * up))
        total += colour * (power / d2) * (albedo * ti.max(towards[1], 0.0) + reflect * lobe)
    return total


@ti.kernel
def retrace(
    cam: ti.types.ndarray(),
    values: ti.types.ndarray(),
    background: ti.types.ndarray(),
    traced: ti.types.ndarray(dtype=ti.f32, ndim=3),
    albedo_out: ti.types.ndarray(dtype=ti.f32, ndim=3),
):
    """render.floor_trace.trace's planes again, in place, for the camera, numbers and background
    given (a pixel off the floor gets depth FAR; its other planes are left, unread)."""
    h = values[HEIGHT]
    color = ti.Vector([values[COLOR], values[COLOR + 1], values[COLOR + 2]])
    light = ti.Vector([values[LIGHT], values[LIGHT + 1], values[LIGHT + 2]])
    key, ambient, fade = values[KEY], values[AMBIENT], values[FADE]
    wet, puddles, puddle_size = values[WET], values[PUDDLES], values[PUDDLE_SIZE]
    eye = ti.Vector([cam[0], cam[1], cam[2]])
    sky = ti.Vector([background[3], background[4], background[5]])
    width, height = traced.shape[1], traced.shape[2]
    for i, j in ti.ndrange(width, height):
        traced[DEPTH, i, j] = FAR
        d = pixel_ray(cam, i + 0.5, j + 0.5)
        if d[1] < 0.0 and eye[1] > h:
            t = (h - eye[1]) / d[1]
            z = t * (d[0] * cam[9] + d[1] * cam[10] + d[2] * cam[11])
            if z >= cam[16]:
                p = eye + t * d
                footprint = t / (cam[12] * ti.max(-d[1], 1e-3))
                albedo = color * _albedo(values, p[0], p[2], footprint)
                wetness = wet
                if wet > 0.0 and puddles < 1.0:
                    mask = _value_noise(p[0] / puddle_size, p[2] / puddle_size, 31)
                    wetness *= 0.15 + 0.85 * ti.min(ti.max((mask - (1.0 - puddles)) * 6.0 + 0.5, 0.0), 1.0)
                albedo *= 1.0 - 0.5 * wetness
                reflect = wetness * (F0_WATER + (1.0 - F0_WATER) * (1.0 + d[1]) ** 5)
                rise = ti.min(-d[1] * 2.5, 1.0)  # the mirrored ray's elevation: grazing rays see the horizon
                seen = ti.Vector([background[0], background[1], background[2]]) * (1.0 - rise) + sky * rise
                fog = 1.0
                if fade > 0.0:
                    fog = ti.exp(-t / fade)
                behind = background_at(background, j, height)
                keyed = key * albedo * (1.0 - ambient) * light[1] * fog
                lamplight = _lamplight(values, p, d, albedo, reflect)
                lit = (key * albedo * ambient + reflect * seen + lamplight) * fog + behind * (1.0 - fog) + keyed
                fogged = albedo * fog
                for c in ti.static(range(3)):
                    traced[CONSTANT + c, i, j] = lit[c]
                    traced[KEYED + c, i, j] = keyed[c]
                    albedo_out[c, i, j] = fogged[c]
                traced[DEPTH, i, j] = z
                traced[REFLECTANCE, i, j] = reflect * fog
