"""Primitives rasterised into a linear HDR float32 RGB buffer (W, H), j up.

All footprints are energy-normalised: a point, streak or strand segment adds exactly its energy
(linear RGB summed over pixels) to the buffer when it lies inside the frame, whatever its size.

- points: bilinear 4 taps below 1 px radius; above, a gaussian with sigma = r / 2 cut at 2 sigma
  (radius clamped to 24 px) and renormalised over its taps (the normalisation is separable:
  sum_x * sum_y, so it costs 2 (2R + 1) exponentials, not (2R + 1)^2). The footprint never shrinks below
  MIN_FOOTPRINT px, so a tiny spark keeps its energy in a stable blob instead of shimmering.
- streaks: motion-blur capsules from x - v * shutter to x, drawn as points every half pixel,
  each with energy / count (so a streak and a point of the same energy have the same total).
- strands: polylines; each segment adds coverage clamp(w/2 + 0.5 - d, 0, 1) (d = pixel-centre
  distance to the segment), renormalised to the segment's energy L * length * width. Segments are
  half-open (a pixel whose nearest point is the segment's end belongs to the next one), so joints
  are not counted twice. Widths below 1 px are drawn 1 px wide and dimmed by the ratio.
- quads: opaque oriented rectangles through a visibility pass, atomic_min of
  (float bits of depth << 32 | slot) per pixel, deterministic whatever the thread schedule;
  then a resolve pass shades the winner two-sided by its normal and a light, with a sheen.
- translucent points: weighted blended order-independent transparency (McGuire & Bavoil 2013):
  accumulate (a c, a) and log(1 - a) per pixel, then composite over what is below.

The opaque layers (a floor, quads) keep each pixel's nearest depth in `depth` (z, m);
points and streaks whose centre lies behind it by more than DEPTH_BIAS of their depth are hidden,
and sprites fade out over `soft` m in front of it (soft particles: a sprite meeting the floor
thins out instead of being cut along a line).

Depth of field: a footprint of radius r px is widened to sqrt(r^2 + c^2), c the circle of
confusion (render.camera): a gaussian of a gaussian, so energy is kept; a sprite's peak opacity
falls by (r / sqrt(r^2 + c^2))^2, so it keeps its summed opacity.

Reflections: with `reflecting(plane_y)` the point and streak layers splat into `reflection`
instead, a buffer of a quarter of the frame's sides (the floor adds it, interpolated, times its
reflectance per pixel as it shades: wet asphalt's reflections are soft anyway), drawn through the
mirrored camera of that size before the opaque layers, skipping particles below the plane and
without the depth test.
"""

import contextlib

import numpy as np
import taichi as ti

from fx import vec3
from fx.quat import rotate

MIN_FOOTPRINT = 0.7  # px
PER_PARTICLE = "per-particle"  # a layer's colour or radius taken from each particle's own column
MAX_RADIUS = 24  # px; larger sprites are clamped (their energy is kept)
SPRITE_REACH = 2.5  # sigmas: a sprite's opacity is cut where it has fallen to exp(-3.1), 4 % of its peak
NO_QUAD = 0x7FFFFFFFFFFFFFFF
FAR = 1e30  # m: the depth of a pixel no opaque layer covers
REFLECTION_SHRINK = 4  # a wet floor's reflections are drawn at a quarter of the frame's width and height
DEPTH_BIAS = 0.02  # a point this fraction of its depth behind a surface still shows (it sits on it)


@ti.func
def blurred_radius(cam: ti.template(), r, z):
    """px: footprint radius r widened by the circle of confusion at depth z (see the module docstring)."""
    coc = cam[17] * ti.abs(cam[18] - 1.0 / ti.max(z, 1e-6))
    return ti.sqrt(r * r + coc * coc)


@ti.func
def camera_project(cam: ti.template(), p):
    """(px, py, depth z, pixels per metre) of world point p under the packed camera (camera.PACKED)."""
    # d = p - eye against the camera's forward, right and up axes, written out: Taichi's Vector.dot
    # is three nested Python functions to compile per call (the same sums, in the same order)
    q = ti.cast(p, ti.f32)
    dx, dy, dz = q[0] - cam[0], q[1] - cam[1], q[2] - cam[2]
    z = dx * cam[9] + dy * cam[10] + dz * cam[11]
    scale = cam[12]
    if cam[15] == 0.0:
        scale = cam[12] / ti.max(z, 1e-6)
    x = cam[13] + scale * (dx * cam[3] + dy * cam[4] + dz * cam[5])
    return x, cam[14] + scale * (dx * cam[6] + dy * cam[7] + dz * cam[8]), z, scale


@ti.func
def pixel_ray(cam: ti.template(), x, y):
    """The unit direction of the perspective camera's ray through pixel position (x, y)."""
    f = cam[12]
    a, b = (x - cam[13]) / f, (y - cam[14]) / f
    d = ti.Vector(
        [cam[9] + a * cam[3] + b * cam[6], cam[10] + a * cam[4] + b * cam[7], cam[11] + a * cam[5] + b * cam[8]]
    )
    return vec3.normalized(d, 0.0)


@ti.func
def background_at(background: ti.template(), j, height):
    """The background's vertical gradient at pixel row j of height: background holds the bottom
    colour, then the top one (linear RGB)."""
    u = (j + 0.5) / height
    bottom = ti.Vector([background[0], background[1], background[2]])
    return bottom * (1 - u) + ti.Vector([background[3], background[4], background[5]]) * u


def background_mix(background: np.ndarray, u) -> list:
    """NumPy, for the host's traces: the background's bottom colour mixed towards its top by u (arrays),
    as its three components; at u = (j + 0.5) / height, background_at's gradient at pixel row j."""
    one = background.dtype.type(1.0)
    return [background[c] * (one - u) + background[3 + c] * u for c in range(3)]


@ti.func
def upsampled(field: ti.template(), i, j, shrink: ti.template()):
    """field, whose texel (a, b) spans pixels shrink a ... shrink (a + 1), bilinearly interpolated at
    the centre of pixel (i, j) (clamped at its edges)."""
    w, h = field.shape
    x, y = (i + 0.5) / shrink - 0.5, (j + 0.5) / shrink - 0.5
    i0, j0 = ti.cast(ti.floor(x), ti.i32), ti.cast(ti.floor(y), ti.i32)
    fx, fy = x - i0, y - j0
    a0, a1 = ti.max(i0, 0), ti.min(i0 + 1, w - 1)
    b0, b1 = ti.max(j0, 0), ti.min(j0 + 1, h - 1)
    return (field[a0, b0] * (1 - fx) + field[a1, b0] * fx) * (1 - fy) + (
        field[a0, b1] * (1 - fx) + field[a1, b1] * fx
    ) * fy


@ti.data_oriented
class Raster:
    """The frame buffers of one resolution (state) and the kernels that draw into them."""

    def __init__(self, width: int, height: int):
        self.width, self.height = width, height
        self.hdr = ti.Vector.field(3, ti.f32, (width, height))
        self.vis = ti.field(ti.i64, (width, height))
        self.accum = ti.Vector.field(4, ti.f32, (width, height))
        self.log_t = ti.field(ti.f32, (width, height))
        # per row, the first and last column this frame's sprites touched (order-free atomic min and
        # max): the composite visits only those, and resets them. They start at (0, 0), a span of one
        # pixel the first composite visits for nothing (a fill would be one more kernel to compile)
        self.span_first = ti.field(ti.i32, height)
        self.span_last = ti.field(ti.i32, height)
        self.depth = ti.field(ti.f32, (width, height))
        self.reflection = None  # made on first use by a reflecting floor (see reflecting)
        self.depth_test = 0  # whether an opaque layer fills `depth` this frame (the renderer sets it)
        self.floor_drawn = False  # whether a render.Floor drew this frame (it sets it; the renderer clears it)
        self.camera_moves = False  # whether the view's camera moves (the renderer sets it; render.CameraPath.moves)
        self.clip_below = -FAR  # m: particles below this height are skipped (reflections)
        self.background = np.zeros(6, np.float32)  # this frame's bottom and top colours (the renderer sets them)
        self.weight = None  # one channel for layers of one colour, allocated on first use (see points)
        self.extras = {}  # buffers other layers keep for this frame size (render.Hair's), made on first use

    # ------------------------------------------------------------------ frame setup
    @ti.kernel
    def clear(
        self,
        background: ti.types.ndarray(),
        opaque: ti.template(),
        backdrop: ti.types.ndarray(dtype=ti.f32, ndim=3),
        backdropped: ti.template(),
    ):
        """Fill with the background's vertical gradient (linear RGB bottom and top), plus (backdropped)
        the backdrop's change to it (a (W, H, 3) array); reset the visibility and depth buffers if used (the OIT
        accumulators are left clear by the composite that reads them)."""
        for i, j in self.hdr:
            self.hdr[i, j] = background_at(background, j, self.height)
            if ti.static(backdropped):
                self.hdr[i, j] += ti.Vector([backdrop[i, j, 0], backdrop[i, j, 1], backdrop[i, j, 2]])
            if ti.static(opaque):
                self.vis[i, j] = ti.i64(NO_QUAD)
                self.depth[i, j] = FAR

    @property
    def reflection_size(self) -> tuple:
        """The reflection buffer's size: a quarter of the frame's sides (a wet floor's reflections are soft)."""
        return -(-self.width // REFLECTION_SHRINK), -(-self.height // REFLECTION_SHRINK)

    def reflecting(self, plane_y: float):
        """A context in which points and streaks draw into `reflection` (cleared first): through a
        mirrored camera, without the depth test, and only particles above plane_y."""
        if self.reflection is None:
            self.reflection = ti.Vector.field(3, ti.f32, self.reflection_size)
        self.reflection.fill(0.0)

        @contextlib.contextmanager
        def scope():
            saved = self.depth_test, self.clip_below
            self.depth_test, self.clip_below = 0, float(plane_y)
            try:
                yield
            finally:
                self.depth_test, self.clip_below = saved

        return scope()

    def energy(self) -> float:
        """Sum of the HDR buffer over pixels and channels (float64)."""
        return float(self.hdr.to_numpy().astype(np.float64).sum())

    # ------------------------------------------------------------------ splats
    @ti.func
    def splat(self, target: ti.template(), px, py, radius, e):
        """Add energy e at pixel position (px, py) with footprint radius (px) into target: the HDR
        buffer (e a vec3) or the one-channel weight buffer (e a scalar, see points)."""
        r = ti.max(radius, MIN_FOOTPRINT)
        if r < 1.0:
            # bilinear: the 4 pixel centres around (px, py); weights sum to 1
            x, y = px - 0.5, py - 0.5
            i0, j0 = ti.cast(ti.floor(x), ti.i32), ti.cast(ti.floor(y), ti.i32)
            fx, fy = x - i0, y - j0
            for tap in range(4):  # not unrolled in Python: each inlined copy costs compile time
                di, dj = tap >> 1, tap & 1
                i, j = i0 + di, j0 + dj
                if 0 <= i < target.shape[0] and 0 <= j < target.shape[1]:
                    w = (fx if di else 1.0 - fx) * (fy if dj else 1.0 - fy)
                    target[i, j] += w * e
        else:
            sigma = ti.min(r, MAX_RADIUS) / 2.0
            reach = ti.cast(ti.ceil(2.0 * sigma), ti.i32)
            ci, cj = ti.cast(ti.floor(px), ti.i32), ti.cast(ti.floor(py), ti.i32)
            inv = 1.0 / (2.0 * sigma * sigma)
            sum_x, sum_y = 0.0, 0.0
            for d in range(-reach, reach + 1):
                dx, dy = ci + d + 0.5 - px, cj + d + 0.5 - py
                sum_x += ti.exp(-dx * dx * inv)
                sum_y += ti.exp(-dy * dy * inv)
            total = sum_x * sum_y
            for di, dj in ti.ndrange((-reach, reach + 1), (-reach, reach + 1)):
                i, j = ci + di, cj + dj
                if 0 <= i < target.shape[0] and 0 <= j < target.shape[1]:
                    dx, dy = i + 0.5 - px, j + 0.5 - py
                    target[i, j] += (ti.exp(-(dx * dx + dy * dy) * inv) / total) * e

    # A layer of one colour splats one channel, a weight, and multiplies it by the colour once per
    # pixel afterwards: a third of the float atomic adds, which are most of a splat's cost; the extra
    # pass over the pixels pays off from MONO_PARTICLES_PER_PIXEL up (fx bench render measures it).
    MONO_PARTICLES_PER_PIXEL = 1 / 8

    def points(
        self, p, cam, *, color, energy: float, radius, shutter: float, streak: bool, nearest: bool, falloff: float
    ) -> None:
        """Additive points (streak=False) or motion-blur streaks over `shutter` seconds.

        color: linear RGB, or PER_PARTICLE (the color column); energy: per particle, times its
        colour; radius: world radius in m, or PER_PARTICLE (the size column); nearest: all energy
        into the one pixel under the point (the cheapest splat; it shimmers as points cross pixel
        edges); falloff: m, beyond this depth z the energy falls as (falloff / z)^2, the light a
        lit (not glowing) object sends to the camera (0: no falloff).

        A pool of fewer than fx.state.SERIAL_BELOW slots (p.serial) splats on one thread, as do its
        sprites: waking the thread pool and the atomic adds' contention between threads cost more
        (measured, at 512x384 and 320x240: 0.4-0.8 ms a frame less on fireworks, rain and dust).
        """
        color, use_color = _uniform_color(color)
        size, use_size = _uniform_radius(radius)
        reflected = self.clip_below > -FAR
        # by capacity, which the kernel loops over: counting the live particles would copy the pool
        mono = (
            not reflected and not use_color and p.capacity >= self.MONO_PARTICLES_PER_PIXEL * self.width * self.height
        )
        if mono and self.weight is None:
            self.weight = ti.field(ti.f32, (self.width, self.height))  # zero; _add_weighted leaves it zero
        self._points(
            p.arena,
            p.base,
            p.capacity,
            cam,
            color,
            energy,
            size,
            shutter,
            use_color,
            use_size,
            streak,
            nearest,
            falloff,
            self.depth_test,
            self.clip_below,
            self.weight if mono else (self.reflection if reflected else self.hdr),
            mono,
            p.serial,
        )
        if mono:
            self._add_weighted(color)

    def sprites(self, p, cam, *, color, alpha: float, radius, soft: float = 0.0) -> None:
        """Soft translucent sprites into the order-independent accumulators (color, radius: as for
        points; soft: m, the fade in front of the opaque depth)."""
        color, use_color = _uniform_color(color)
        size, use_size = _uniform_radius(radius)
        self.translucent(
            p.arena, p.base, p.capacity, cam, color, alpha, size, soft, self.depth_test, use_color, use_size, p.serial
        )

    @ti.kernel
    def _add_weighted(self, color: ti.types.ndarray()):
        """hdr += weight x color, and weight back to zero."""
        c = ti.Vector([color[0], color[1], color[2]])
        for i, j in self.weight:
            w = self.weight[i, j]
            if w != 0.0:
                self.hdr[i, j] += w * c
                self.weight[i, j] = 0.0

    @ti.kernel
    def _points(
        self,
        p: ti.template(),
        base: ti.i32,
        n: ti.i32,
        cam: ti.types.ndarray(),
        color: ti.types.ndarray(),
        energy: float,
        size: float,
        shutter: float,
        use_color: ti.template(),
        use_size: ti.template(),
        streak: ti.i32,
        nearest: ti.i32,
        falloff: float,
        depth_test: ti.i32,
        clip_below: float,
        target: ti.template(),
        mono: ti.template(),
        serial: ti.template(),
    ):
        """points() into target: the HDR buffer, the reflection buffer, or (mono) the weight buffer
        with scalar energies. streak, nearest and the depth test are run-time flags: points and
        streaks of a pool share one compile. serial: one thread (see Raster.points)."""
        ti.loop_config(serialize=serial)
        for k in range(base, base + n):
            if p.alive[k] and p.pos[k][1] >= clip_below:
                x = p.pos[k]
                px, py, z, ppu = camera_project(cam, x)
                if z >= cam[16] and not (depth_test and self.hidden(px, py, z)):
                    c, radius = _color_and_radius(p, k, color, size, use_color, use_size)
                    e = _energy(energy, c, mono)
                    if falloff > 0.0 and z > falloff:
                        e *= (falloff / z) ** 2
                    # a point is a streak of one sample from (px, py) to itself (at u = 0.5, exactly
                    # (px, py) and e): one inlined copy of the splat for both
                    qx, qy, count = px, py, 1
                    if streak:
                        qx, qy, qz, qppu = camera_project(cam, x - p.vel[k] * shutter)
                        if qz < cam[16]:
                            qx, qy = px, py
                        length = ti.sqrt((px - qx) ** 2 + (py - qy) ** 2)
                        count = ti.min(ti.cast(ti.ceil(length / 0.5), ti.i32), 512) + 1
                    if nearest and not streak:
                        i, j = ti.cast(ti.floor(px), ti.i32), ti.cast(ti.floor(py), ti.i32)
                        if 0 <= i < target.shape[0] and 0 <= j < target.shape[1]:
                            target[i, j] += e
                    else:
                        footprint = blurred_radius(cam, radius * ppu, z)
                        for s in range(count):
                            u = (s + 0.5) / count
                            self.splat(target, qx + u * (px - qx), qy + u * (py - qy), footprint, e / count)

    @ti.func
    def hidden(self, px, py, z):
        """Whether a point at pixel position (px, py) and depth z lies behind the opaque depth there."""
        i, j = ti.cast(ti.floor(px), ti.i32), ti.cast(ti.floor(py), ti.i32)
        out = False
        if 0 <= i < self.width and 0 <= j < self.height:
            out = self.depth[i, j] < z * (1.0 - DEPTH_BIAS)
        return out

    def strands(self, p, cam, root, tip, radiance: float, width: float, nodes: int, strand_count: int) -> None:
        """Strands of `nodes` consecutive slots each of pool p (strand s = its slots s*nodes ...
        s*nodes + nodes - 1), colour from root to tip, world width `width` m, radiance per px^2."""
        self._strands(p.arena, p.base, cam, root, tip, radiance, width, nodes, strand_count)

    @ti.kernel
    def _strands(
        self,
        p: ti.template(),
        base: ti.i32,
        cam: ti.types.ndarray(),
        root: ti.types.ndarray(),
        tip: ti.types.ndarray(),
        radiance: float,
        width: float,
        nodes: ti.i32,
        strand_count: ti.i32,
    ):
        for seg in range(strand_count * (nodes - 1)):
            s, k = seg // (nodes - 1), seg % (nodes - 1)
            a_slot = base + s * nodes + k
            ax, ay, az, appu = camera_project(cam, p.pos[a_slot])
            bx, by, bz, bppu = camera_project(cam, p.pos[a_slot + 1])
            if az >= cam[16] and bz >= cam[16] and p.alive[a_slot] and p.alive[a_slot + 1]:
                u = (k + 0.5) / (nodes - 1)
                c = ti.Vector([root[0], root[1], root[2]]) * (1 - u) + ti.Vector([tip[0], tip[1], tip[2]]) * u
                w_true = width * 0.5 * (appu + bppu)
                w = ti.max(w_true, 1.0)
                dx, dy = bx - ax, by - ay
                length2 = dx * dx + dy * dy
                length = ti.sqrt(length2)
                last = k == nodes - 2
                e = radiance * c * (w_true / w) * ti.max(length, 1e-3) * w
                reach = w / 2 + 1.0
                i0 = ti.max(ti.cast(ti.floor(ti.min(ax, bx) - reach), ti.i32), 0)
                i1 = ti.min(ti.cast(ti.ceil(ti.max(ax, bx) + reach), ti.i32), self.width - 1)
                j0 = ti.max(ti.cast(ti.floor(ti.min(ay, by) - reach), ti.i32), 0)
                j1 = ti.min(ti.cast(ti.ceil(ti.max(ay, by) + reach), ti.i32), self.height - 1)
                total = 0.0
                for pass_ in ti.static(range(2)):
                    for i, j in ti.ndrange((i0, i1 + 1), (j0, j1 + 1)):
                        qx, qy = i + 0.5 - ax, j + 0.5 - ay
                        t = (qx * dx + qy * dy) / ti.max(length2, 1e-12)
                        if t < 1.0 or last:  # half-open: the end belongs to the next segment
                            t = ti.min(ti.max(t, 0.0), 1.0)
                            ex, ey = qx - t * dx, qy - t * dy
                            cover = ti.min(ti.max(w / 2 + 0.5 - ti.sqrt(ex * ex + ey * ey), 0.0), 1.0)
                            if ti.static(pass_ == 0):
                                total += cover
                            elif cover > 0.0:
                                self.hdr[i, j] += (cover / total) * e

    def quads_visibility(self, p, cam, half_w: float, half_h: float) -> None:
        """Depth test of pool p's oriented rectangles (body x-y plane, normal +z, from `orientation`)."""
        self._quads_visibility(p.arena, p.base, p.capacity, cam, half_w, half_h)

    def quads_resolve(self, p, cam, shading) -> None:
        """Shade each pixel's winning quad of pool p where it is nearer than the opaque depth (and
        record its depth there); shading: the numbers of Quads.shading()."""
        self._quads_resolve(p.arena, cam, shading)

    @ti.kernel
    def _quads_visibility(
        self, p: ti.template(), base: ti.i32, n: ti.i32, cam: ti.types.ndarray(), half_w: float, half_h: float
    ):
        for k in range(base, base + n):
            if p.alive[k]:
                q = ti.cast(p.orientation[k], ti.f32)
                centre = ti.cast(p.pos[k], ti.f32)
                cx, cy, cz, cppu = camera_project(cam, centre)
                if cz >= cam[16]:
                    ex = rotate(q, ti.Vector([half_w, 0.0, 0.0]))
                    ey = rotate(q, ti.Vector([0.0, half_h, 0.0]))
                    xs = ti.Vector([0.0, 0.0, 0.0, 0.0])
                    ys = ti.Vector([0.0, 0.0, 0.0, 0.0])
                    for c in ti.static(range(4)):
                        sx = 1.0 if c == 0 or c == 3 else -1.0
                        sy = 1.0 if c < 2 else -1.0
                        vx, vy, vz, vppu = camera_project(cam, centre + sx * ex + sy * ey)
                        xs[c], ys[c] = vx, vy
                    i0 = ti.max(ti.cast(ti.floor(xs.min()), ti.i32), 0)
                    i1 = ti.min(ti.cast(ti.ceil(xs.max()), ti.i32), self.width - 1)
                    j0 = ti.max(ti.cast(ti.floor(ys.min()), ti.i32), 0)
                    j1 = ti.min(ti.cast(ti.ceil(ys.max()), ti.i32), self.height - 1)
                    key = (ti.cast(ti.bit_cast(ti.max(cz, 0.0), ti.i32), ti.i64) << 32) | ti.cast(k, ti.i64)
                    for i, j in ti.ndrange((i0, i1 + 1), (j0, j1 + 1)):
                        if _inside_quad(xs, ys, i + 0.5, j + 0.5):
                            ti.atomic_min(self.vis[i, j], key)

    @ti.kernel
    def _quads_resolve(self, p: ti.template(), cam: ti.types.ndarray(), shading: ti.types.ndarray()):
        """colour x brightness x (ambient + (1 - ambient) |n . l|) x (1 on the side facing the
        camera, `back` on the other), plus sheen x (n . h)^exponent in white, h the half vector of
        the light and the view (Blinn-Phong on the side facing the camera)."""
        l_dir = ti.Vector([shading[0], shading[1], shading[2]])
        energy, ambient, sheen, exponent, back = shading[3], shading[4], shading[5], shading[6], shading[7]
        eye = ti.Vector([cam[0], cam[1], cam[2]])
        for i, j in self.vis:
            key = self.vis[i, j]
            if key != ti.i64(NO_QUAD):
                z = ti.bit_cast(ti.cast(key >> 32, ti.i32), ti.f32)
                if z <= self.depth[i, j]:
                    k = ti.cast(key & ti.i64(0xFFFFFFFF), ti.i32)
                    n = rotate(ti.cast(p.orientation[k], ti.f32), ti.Vector([0.0, 0.0, 1.0]))
                    view = vec3.normalized(eye - ti.cast(p.pos[k], ti.f32), 0.0)
                    facing = 1.0
                    if vec3.dot(n, view) < 0.0:
                        n, facing = -n, back
                    half = vec3.normalized(l_dir + view, 0.0)
                    shade = ambient + (1.0 - ambient) * ti.abs(vec3.dot(n, l_dir))
                    glint = sheen * ti.max(vec3.dot(n, half), 0.0) ** exponent
                    self.hdr[i, j] = energy * (shade * facing * ti.cast(p.color[k], ti.f32) + glint)
                    self.depth[i, j] = z

    @ti.kernel
    def translucent(
        self,
        p: ti.template(),
        base: ti.i32,
        n: ti.i32,
        cam: ti.types.ndarray(),
        color: ti.types.ndarray(),
        alpha: float,
        size: float,
        soft: float,
        depth_test: ti.i32,
        use_color: ti.template(),
        use_size: ti.template(),
        serial: ti.template(),
    ):
        """Soft translucent sprites (gaussian alpha, peak `alpha`) into the WBOIT accumulators, each
        tap faded by clamp((depth - z) / soft, 0, 1) in front of the opaque depth. serial: one thread
        (see Raster.points)."""
        ti.loop_config(serialize=serial)
        for k in range(base, base + n):
            if p.alive[k]:
                px, py, z, ppu = camera_project(cam, p.pos[k])
                if z >= cam[16]:
                    c, radius = _color_and_radius(p, k, color, size, use_color, use_size)
                    sharp = radius * ppu
                    wide = blurred_radius(cam, sharp, z)
                    r = ti.min(ti.max(wide, MIN_FOOTPRINT), MAX_RADIUS)
                    a0 = alpha * ti.min(1.0, (sharp / r) ** 2)  # sub-footprint or defocused motes fade, not vanish
                    sigma = r / 2.0
                    inv = 1.0 / (2.0 * sigma * sigma)
                    reach = ti.cast(ti.ceil(SPRITE_REACH * sigma), ti.i32)
                    ci, cj = ti.cast(ti.floor(px), ti.i32), ti.cast(ti.floor(py), ti.i32)
                    for dj in range(-reach, reach + 1):
                        j = cj + dj
                        if 0 <= j < self.height:
                            ti.atomic_min(self.span_first[j], ti.max(ci - reach, 0))
                            ti.atomic_max(self.span_last[j], ti.min(ci + reach, self.width - 1))
                            dy = j + 0.5 - py
                            row = a0 * ti.exp(-dy * dy * inv)
                            # along the row the gaussian by recurrence, g(x + 1) = g(x) q(x), q(x + 1) =
                            # q(x) e^(-2 inv): two products a tap instead of an exponential
                            dx = ci - reach + 0.5 - px
                            g = ti.exp(-dx * dx * inv)
                            q = ti.exp(-(2.0 * dx + 1.0) * inv)
                            step = ti.exp(-2.0 * inv)
                            for di in range(-reach, reach + 1):
                                i = ci + di
                                if 0 <= i < self.width:
                                    a = ti.min(row * g, 0.999)
                                    if depth_test:
                                        gap = self.depth[i, j] - z
                                        a *= ti.min(ti.max(gap / ti.max(soft, 1e-6), 0.0), 1.0)
                                    self.accum[i, j] += ti.Vector([a * c[0], a * c[1], a * c[2], a])
                                    self.log_t[i, j] += ti.log(1.0 - a)
                                g *= q
                                q *= step

    @ti.kernel
    def composite_translucent(self):
        """hdr = hdr T + (sum a c / sum a) (1 - T), T = prod (1 - a), on each row's span the sprites
        touched, leaving the accumulators there clear for the next frame; then the spans reset."""
        for i, j in self.hdr:
            if self.span_first[j] <= i <= self.span_last[j]:
                acc = self.accum[i, j]
                if acc[3] > 0.0:
                    t = ti.exp(self.log_t[i, j])
                    average = ti.Vector([acc[0], acc[1], acc[2]]) / acc[3]
                    self.hdr[i, j] = self.hdr[i, j] * t + average * (1.0 - t)
                    self.accum[i, j] = ti.Vector([0.0, 0.0, 0.0, 0.0])
                    self.log_t[i, j] = 0.0
        for j in self.span_first:
            self.span_first[j], self.span_last[j] = self.width, -1


def _uniform_color(color):
    """(the kernel's colour array, whether each particle brings its own)."""
    own = isinstance(color, str) and color == PER_PARTICLE
    return np.asarray((1.0, 1.0, 1.0) if own else color, dtype=np.float32), own


def _uniform_radius(radius):
    """(the kernel's radius in m, whether each particle brings its own)."""
    own = isinstance(radius, str) and radius == PER_PARTICLE
    return (0.0 if own else float(radius)), own


@ti.func
def _energy(energy, c, mono: ti.template()):
    """A particle's energy: a scalar weight for a one-colour layer (mono), else times its colour."""
    if ti.static(mono):
        return energy
    else:
        return energy * c


@ti.func
def _color_and_radius(
    p: ti.template(), k, color: ti.template(), size, use_color: ti.template(), use_size: ti.template()
):
    """A particle's colour (its color column, or the layer's) and world radius (size column, or the layer's)."""
    c = ti.Vector([color[0], color[1], color[2]])
    if ti.static(use_color):
        c = ti.cast(p.color[k], ti.f32)
    radius = size
    if ti.static(use_size):
        radius = ti.cast(p.size[k], ti.f32)
    return c, radius


@ti.func
def _inside_quad(xs, ys, x, y):
    """Whether (x, y) lies inside the convex quad with corners (xs[c], ys[c]) in order, either winding."""
    sign_pos, sign_neg = 0, 0
    for c in ti.static(range(4)):
        n = (c + 1) % 4
        cross = (xs[n] - xs[c]) * (y - ys[c]) - (ys[n] - ys[c]) * (x - xs[c])
        if cross > 0:
            sign_pos += 1
        elif cross < 0:
            sign_neg += 1
    return sign_pos == 0 or sign_neg == 0
