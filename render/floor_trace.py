"""The floor's still parts per pixel, traced on the host (NumPy, float32): what render.Floor shades each
frame under a still camera, traced once for a camera, the floor's numbers and the background.

It is the model render.floor's docstring gives (the ray's hit on the plane, the pattern's albedo
faded below a pixel's footprint, puddles, Schlick's reflectance, fog, the lamps' light and their
glossy mirror images); done once and not every frame, it need not be a kernel, and a kernel would
cost every fresh process its compilation (about 0.1 s here) for one call.

trace() returns two arrays of planes, each indexed [i, j] with j up like the HDR buffer (planes: a
frame's pass reads the depth of every pixel and the rest only where the floor shows):
- TRACED (1 + 3 + 3 + 1, W, H): the depth z in m (FAR off the floor), the colour fully lit
  (`constant`: key and ambient light, the reflected sky, the lamps, the fog), the key light's part
  that shadows dim (`keyed`) and the reflectance times the fog;
- ALBEDO (3, W, H): the albedo times the fog (a light shaft lights it).
"""

import math

import numpy as np

from fx.memory import small_pages
from render.camera import through_pixels
from render.raster import FAR, background_mix

F32 = np.float32
DEPTH, CONSTANT, KEYED, REFLECTANCE = 0, 1, 4, 7  # each part's first plane
TRACED_WIDTH = 8
F0_WATER = 0.02
STREAK = 8.0  # how much longer than wide a lamp's mirror image is on wet ground
# where each number sits in Floor.values()
HEIGHT, COLOR, PATTERN, SPACING, CONTRAST, LINE, GRAIN, LIGHT = 0, 1, 4, 5, 6, 7, 8, 9
KEY, AMBIENT, FADE, SHADOW_RADIUS, SHADOW, SOFTNESS, WET, PUDDLES, PUDDLE_SIZE = range(12, 21)
LAMP_COUNT, LAMP_POWER, GLOSS, LAMP_COLOR, LAMP_AT = 21, 22, 23, 24, 27  # then 3 numbers a lamp


def _unsigned(a: np.ndarray) -> np.ndarray:
    """Integers as u32, wrapping as a cast does (two's complement)."""
    return np.asarray(a).astype(np.int64).astype(np.uint32)


def lattice_hash(i: np.ndarray, j: np.ndarray, salt: int) -> np.ndarray:
    """Floats in [0, 1) from two integer arrays (a deterministic lattice hash, exactly representable)."""
    with np.errstate(over="ignore"):
        h = (_unsigned(i) * np.uint32(0x8DA6B343)) ^ (_unsigned(j) * np.uint32(0xD8163841)) ^ np.uint32(salt)
        h = (h ^ (h >> np.uint32(13))) * np.uint32(0x5BD1E995)
        h = h ^ (h >> np.uint32(15))
    return (h >> np.uint32(8)).astype(F32) / F32(16777216.0)


def value_noise(x: np.ndarray, y: np.ndarray, salt: int) -> np.ndarray:
    """Smooth value noise in [0, 1) at (x, y) (lattice spacing 1): the lattice's hashes blended by
    the smoothstep of the position in its cell."""
    i, j = np.floor(x), np.floor(y)
    fx, fy = x - i, y - j
    ux, uy = fx * fx * (F32(3.0) - F32(2.0) * fx), fy * fy * (F32(3.0) - F32(2.0) * fy)
    a, b = i.astype(np.int64), j.astype(np.int64)
    n00, n10 = lattice_hash(a, b, salt), lattice_hash(a + 1, b, salt)
    n01, n11 = lattice_hash(a, b + 1, salt), lattice_hash(a + 1, b + 1, salt)
    return (n00 * (F32(1) - ux) + n10 * ux) * (F32(1) - uy) + (n01 * (F32(1) - ux) + n11 * ux) * uy


def _band(u: np.ndarray, width, footprint: np.ndarray) -> np.ndarray:
    """Coverage of lines `width` wide centred on the integers of u, box-filtered over `footprint`
    (all in periods): the overlap of the pixel's box with the nearest line, over the box."""
    d = np.abs(u - np.round(u))
    w = np.maximum(footprint, F32(1e-6))
    overlap = np.minimum(d + w / F32(2), width / F32(2)) - np.maximum(d - w / F32(2), -width / F32(2))
    return np.minimum(np.maximum(overlap, F32(0.0)) / w, F32(1.0))


def albedo_factor(values: np.ndarray, x: np.ndarray, z: np.ndarray, footprint: np.ndarray) -> np.ndarray:
    """The pattern's albedo factor at floor points (x, z) for pixel footprints (m)."""
    pattern, spacing, contrast = values[PATTERN], values[SPACING], values[CONTRAST]
    line, grain = values[LINE] / spacing, values[GRAIN]
    u, v, f = x / spacing, z / spacing, footprint / spacing
    fade = np.clip(F32(1.5) - f * F32(2.0), F32(0.0), F32(1.0))  # a period under two footprints fades to its mean
    tone = np.ones_like(x)
    if pattern == 1.0:  # grid
        tone = F32(1.0) - contrast * np.maximum(_band(u, line, f), _band(v, line, f))
    elif pattern == 2.0:  # tiles: a checker plus grout
        parity = ((np.floor(u).astype(np.int64) + np.floor(v).astype(np.int64)) & 1).astype(F32)
        check = F32(1.0) + contrast * (F32(0.5) - parity) * fade
        tone = check * (F32(1.0) - F32(0.8) * np.maximum(_band(u, line, f), _band(v, line, f)))
    elif pattern == 3.0:  # boards along z: each plank its tone, with grain along it
        plank = np.floor(u)
        tone_plank = F32(1.0) + contrast * (lattice_hash(plank.astype(np.int64), 7, 11) - F32(0.5)) * fade
        streak_fade = np.clip(F32(1.5) - f * F32(16.0), F32(0.0), F32(1.0))  # the grain is 8 times finer than a plank
        streak = value_noise(u * F32(8.0), v * F32(0.7) + plank * F32(3.1), 23) - F32(0.5)
        gap = _band(u, line, f)
        tone = (tone_plank + contrast * F32(0.8) * streak * streak_fade) * (F32(1.0) - F32(0.7) * gap)
    if grain > 0.0:
        tone = tone * (F32(1.0) + grain * (value_noise(x * F32(3.0), z * F32(3.0), 5) - F32(0.5)) * F32(2.0) * fade)
    return tone


def lamplight(values: np.ndarray, p, d, albedo, reflect: np.ndarray) -> list:
    """The lamps' light off floor points p seen along rays d (x, y, z components, arrays of n): diffuse,
    and mirrored in the glossy lobe (see render.floor's docstring); albedo: its components."""
    colour = values[LAMP_COLOR : LAMP_COLOR + 3]
    power, gloss = values[LAMP_POWER], values[GLOSS]
    total = [np.zeros_like(reflect) for _ in range(3)]
    m0, m1, m2 = d[0], -d[1], d[2]
    for k in range(int(values[LAMP_COUNT])):
        at = LAMP_AT + 3 * k
        q = [values[at + c] - p[c] for c in range(3)]
        d2 = np.maximum(q[0] * q[0] + q[1] * q[1] + q[2] * q[2], F32(1e-6))
        root = np.sqrt(d2)
        towards = [q[c] / root for c in range(3)]
        # the angles between the mirrored ray and the lamp, across and up: the lobe is STREAK times
        # longer up (a wet road's rough film smears a light's mirror image towards the eye)
        across = np.arctan2(m0 * towards[2] - m2 * towards[0], m0 * towards[0] + m2 * towards[2])
        up = (towards[1] - m1) / F32(STREAK)
        lobe = gloss / F32(2.0 * math.pi * STREAK) * np.exp(F32(-0.5) * gloss * (across * across + up * up))
        diffuse, glint, falloff = np.maximum(towards[1], F32(0.0)), reflect * lobe, power / d2
        for c in range(3):
            total[c] += colour[c] * falloff * (albedo[c] * diffuse + glint)
    return total


def trace(camera_packed: np.ndarray, values: np.ndarray, background: np.ndarray, width: int, height: int):
    """(TRACED, ALBEDO) of the floor for a frame of width x height (see the module docstring). Vectors
    are worked on as their three components, arrays of one number a pixel (faster in NumPy than
    (n, 3) arrays; the same arithmetic)."""
    cam, v = np.asarray(camera_packed, F32), np.asarray(values, F32)
    background = np.asarray(background, F32)
    traced = small_pages((TRACED_WIDTH, width, height), F32)  # (6 MB at 512 x 384: see fx.memory)
    traced[DEPTH] = F32(FAR)
    albedo_out = small_pages((3, width, height), F32)
    h, eye = v[HEIGHT], cam[0:3]
    if not eye[1] > h:  # an eye below the plane sees none of it
        return traced, albedo_out
    i, j = (a.ravel() for a in np.meshgrid(np.arange(width, dtype=F32), np.arange(height, dtype=F32), indexing="ij"))
    raw = through_pixels(cam, i + F32(0.5), j + F32(0.5), cam[9:12])
    inverse = F32(1.0) / np.sqrt(raw[0] * raw[0] + raw[1] * raw[1] + raw[2] * raw[2])
    down = np.flatnonzero(inverse * raw[1] < 0.0)
    d = [(inverse * raw[c])[down] for c in range(3)]
    t = (h - eye[1]) / d[1]
    z = t * (d[0] * cam[9] + d[1] * cam[10] + d[2] * cam[11])
    near = np.flatnonzero(z >= cam[16])
    pixels, t, z = down[near], t[near], z[near]
    d = [component[near] for component in d]
    p = [eye[c] + t * d[c] for c in range(3)]
    footprint = t / (cam[12] * np.maximum(-d[1], F32(1e-3)))
    factor = albedo_factor(v, p[0], p[2], footprint)
    wetness = np.full(len(t), v[WET], F32)
    if v[WET] > 0.0 and v[PUDDLES] < 1.0:
        mask = value_noise(p[0] / v[PUDDLE_SIZE], p[2] / v[PUDDLE_SIZE], 31)
        standing = np.clip((mask - (F32(1.0) - v[PUDDLES])) * F32(6.0) + F32(0.5), F32(0.0), F32(1.0))
        wetness = wetness * (F32(0.15) + F32(0.85) * standing)
    darker = F32(1.0) - F32(0.5) * wetness
    albedo = [v[COLOR + c] * factor * darker for c in range(3)]
    reflect = wetness * (F32(F0_WATER) + F32(1.0 - F0_WATER) * (F32(1.0) + d[1]) ** 5)
    rise = np.minimum(-d[1] * F32(2.5), F32(1.0))  # the mirrored ray's elevation: grazing rays see the horizon
    fog = np.exp(-t / v[FADE]) if v[FADE] > 0.0 else np.ones_like(t)
    u = (j[pixels] + F32(0.5)) / F32(height)
    key, ambient = v[KEY], v[AMBIENT]
    lamps = lamplight(v, p, d, albedo, reflect)
    planes, albedos = traced.reshape(TRACED_WIDTH, -1), albedo_out.reshape(3, -1)
    planes[DEPTH, pixels] = z
    planes[REFLECTANCE, pixels] = reflect * fog
    seens, behinds = background_mix(background, rise), background_mix(background, u)
    for c in range(3):
        seen, behind = seens[c], behinds[c]
        keyed = key * albedo[c] * (F32(1.0) - ambient) * v[LIGHT + 1] * fog
        lit = (key * albedo[c] * ambient + reflect * seen + lamps[c]) * fog + behind * (F32(1.0) - fog)
        planes[CONSTANT + c, pixels] = lit + keyed
        planes[KEYED + c, pixels] = keyed
        albedos[c, pixels] = albedo[c] * fog
    return traced, albedo_out
