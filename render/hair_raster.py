"""Hair drawn as an opaque, self-shadowed mass over and behind a lit head (state: the buffers of one
frame size; the kernels). render.Hair is the layer that says what to draw; this draws it.

Per frame (five launches):

1. children: each rendered strand c is a blend of three guides (its parent g0 and two neighbours on
   the scalp) with weights w, sampled at k * lam_c (its length factor), clumped toward the parent by
   clump * t^CLUMP_SHAPE (t = k / (nodes - 1), 0 at the root) and wound by frizz * t in a helix of
   FRIZZ_TURNS turns about the parent's chord (root to tip); a node inside the head sphere is moved
   onto it.
2. deep opacity map (Yuksel & Keyser 2008): from the key light, orthographic over a square of
   2 * extent m about the head. Every s-th child stands for itself and the s - 1 after it, s =
   min(SHADOW_STRIDE, children a guide has) (the shadows of every second child looked the same,
   measured: 0.14 of a level apart on average): each texel keeps the depth d0 of the nearest of its
   nodes (integer atomic min), and each node adds s sigma * width * segment / texel area to one of
   three layers of its texel, [d0, d0 + D), [d0 + D, d0 + 3D) or [d0 + 3D, inf), in fixed point
   (integer adds: the same bits in any thread order). The layers are blurred by a [1, 2, 1] tent each
   way (soft strand shadows), and a texel no node fell in takes its neighbours' nearest depth0 (the
   filled map, which the frame reads). A point at depth d reads the layers before its own in full and
   its own linearly over its width (D, 2D, and 4D for the open last one), bilinearly over texels, and
   its light is exp(-opacity); the head sphere blocks the light analytically.
3. visibility: a strand is thinner than a pixel, so each segment is stepped at one sample a pixel
   along its longer screen axis, each sample landing in one subpixel of a supersample x supersample
   grid, which keeps the nearest segment by an integer atomic min of (float bits of depth << 32 |
   segment): the same picture whatever the thread order. A segment whose ends the head hides from
   the eye is skipped. The subpixels start empty: the resolve empties each as it reads it.
4. resolve: the segments some subpixel shows are shaded once each (at their midpoints), then each
   subpixel shows the nearer of its segment and the body (ray-traced), shaded:
   hair  c (a(s) + I sqrt(1 - (T.L)^2) s) + I s (R + TRT c), I the light's intensity, T the segment's unit
         tangent, L and V the directions to the light and the eye, H = (L + V)/|L + V|, theta the
         angle of H from the normal plane of T (sin theta = T.H) and the two Marschner-style lobes
         R = k_r cos(theta - alpha_r)^p_r, TRT = k_trt cos(theta - alpha_trt)^p_trt, shifted by
         alpha_r = -ALPHA_R and alpha_trt = +1.5 ALPHA_R along the strand (Marschner et al. 2003);
         s the light's transmittance, a(s) = ambient (AMBIENT_FLOOR + (1 - AMBIENT_FLOOR) s);
   body  (a sphere for the head, a capsule for the neck, an ellipsoid for the shoulders)
         albedo (ambient + I max(0, (N.L + w) / (1 + w)) s), w = SKIN_WRAP (wrap diffuse), plus a face
         cue in the head's frame (eyes, brows and a mouth darker, from its orientation), and the
         scalp under the roots (a cap in the head's frame) in the roots' colour, in combed lines.
   The pixel is the mean of its subpixels, the background where neither is.
"""

import math

import taichi as ti

from fx import vec3
from render.raster import camera_project

NO_HIT = 0x7FFFFFFFFFFFFFFF
OPACITY_SCALE = 4096.0  # fixed point of the deep opacity layers (1/4096 of an optical depth)
LAYERS = 3
EMPTY_DEPTH = 0x7149F2CA  # the float bits of 1e30 m: a texel no strand node fell in (finite, unlike NaN bits)
SHADOW_STRIDE = 4  # the map is of every fourth child, each adding four times its own (a quarter of the cost)
CLUMP_SHAPE = 0.7
FRIZZ_TURNS = 2.5
ALPHA_R = math.radians(6.0)
SKIN_WRAP = 0.35
AMBIENT_FLOOR = 0.5  # the sky's light left deep in the hair (its shadowed side keeps its strands)
SCALP_EDGE = 0.08  # the hairline's softness, in the cosine of the angle from the scalp's centre
SCALP_LINES = 140.0  # combed lines on the scalp (front to back), in radians of phase per head radius across
# the neck, in head radii: a capsule from NECK_TOP to NECK_BOTTOM below the centre, NECK_BACK behind it
NECK_TOP, NECK_BOTTOM, NECK_BACK, NECK_RADIUS = 0.5, 2.8, 0.12, 0.4
TORSO = (0.0, -3.4, -0.1, 2.5, 1.3, 1.0)  # the shoulders' ellipsoid: centre and semi-axes, head radii
CLOTH = (0.018, 0.02, 0.026)  # linear RGB albedo of the shoulders' cloth


@ti.data_oriented
class HairRaster:
    """Buffers for hair in frames of one size (state): the subpixel visibility and the light's map."""

    def __init__(self, width: int, height: int, supersample: int, shadow_size: int):
        self.width, self.height, self.ss = width, height, supersample
        self.vis = ti.field(ti.i64, (width * supersample, height * supersample))
        # resolve leaves vis empty (NO_HIT) for the next frame as it reads it: a frame's visibility clears
        # it only where no resolve has (a new buffer, whose zeros are not NO_HIT)
        self.vis_empty = False
        self.shadow_size = shadow_size
        self.depth0 = ti.field(ti.i32, (shadow_size, shadow_size))
        self.opacity = ti.field(ti.i32, (shadow_size, shadow_size, LAYERS))
        self.blurred = ti.field(ti.i32, (shadow_size, shadow_size, LAYERS))
        self.filled = ti.field(ti.i32, (shadow_size, shadow_size))

    # ------------------------------------------------------------------ 1. children
    @ti.kernel
    def children(
        self,
        guides: ti.template(),
        base: ti.i32,
        nodes: ti.i32,
        parents: ti.types.ndarray(),
        weights: ti.types.ndarray(),
        lam: ti.types.ndarray(),
        phase: ti.types.ndarray(),
        profile: ti.types.ndarray(),
        head: ti.types.ndarray(),
        frizz: ti.f32,
        out: ti.types.ndarray(),
    ):
        """out[c * nodes + k] = node k of child c (m), from the guides' positions (see the docstring)."""
        count = parents.shape[0]
        centre = ti.Vector([head[0], head[1], head[2]])
        radius = head[3]
        for c in range(count):  # a thread a child: its numbers are read once
            lam_c, cos_p, sin_p = lam[c], phase[c, 0], phase[c, 1]
            w0, w1, w2 = weights[c, 0], weights[c, 1], weights[c, 2]
            first0 = base + parents[c, 0] * nodes
            first1 = base + parents[c, 1] * nodes
            first2 = base + parents[c, 2] * nodes
            # the helix winds about the parent's chord (root to tip): one frame a child, not a node
            chord = ti.cast(guides.pos[first0 + nodes - 1], ti.f32) - ti.cast(guides.pos[first0], ti.f32)
            e1 = ti.Vector([-chord[2], 0.0, chord[0]])  # chord x (0, 1, 0)
            if vec3.norm_sqr(e1) < 1e-6 * vec3.norm_sqr(chord) + 1e-30:
                e1 = ti.Vector([0.0, chord[2], -chord[1]])  # chord x (1, 0, 0)
            e1 *= ti.rsqrt(ti.max(vec3.norm_sqr(e1), 1e-30))
            e2 = vec3.cross(chord, e1) * ti.rsqrt(ti.max(vec3.norm_sqr(chord), 1e-30))
            for k in range(nodes):
                s = k * lam_c
                k0 = ti.min(ti.cast(s, ti.i32), nodes - 2)  # s >= 0: the cast is the floor
                f = s - k0
                a0, b0 = ti.cast(guides.pos[first0 + k0], ti.f32), ti.cast(guides.pos[first0 + k0 + 1], ti.f32)
                a1, b1 = ti.cast(guides.pos[first1 + k0], ti.f32), ti.cast(guides.pos[first1 + k0 + 1], ti.f32)
                a2, b2 = ti.cast(guides.pos[first2 + k0], ti.f32), ti.cast(guides.pos[first2 + k0 + 1], ti.f32)
                g0 = a0 + f * (b0 - a0)
                x = w0 * g0 + w1 * (a1 + f * (b1 - a1)) + w2 * (a2 + f * (b2 - a2))
                x += profile[k, 0] * (g0 - x)
                if frizz > 0.0:
                    # cos and sin of phase_c + 2 pi turns t_k from the child's and the node's (no trig here)
                    cos_a = cos_p * profile[k, 1] - sin_p * profile[k, 2]
                    sin_a = sin_p * profile[k, 1] + cos_p * profile[k, 2]
                    x += (frizz * profile[k, 3]) * (cos_a * e1 + sin_a * e2)
                r = x - centre
                r2 = vec3.norm_sqr(r)
                if r2 < radius * radius:
                    x = centre + (radius * ti.rsqrt(ti.max(r2, 1e-30))) * r
                n = c * nodes + k
                out[n, 0], out[n, 1], out[n, 2] = x[0], x[1], x[2]

    # ------------------------------------------------------------------ 2. deep opacity map
    @ti.func
    def light_coords(self, light: ti.template(), x):
        """(u, v) texel coordinates and depth (m) of x in the light's orthographic map; light packs the
        map's centre (0:3), right (3:6), up (6:9), direction of travel (9:12) and half extent (12)."""
        d = x - ti.Vector([light[0], light[1], light[2]])
        extent = light[12]
        scale = self.shadow_size / (2.0 * extent)
        u = (vec3.dot(d, ti.Vector([light[3], light[4], light[5]])) + extent) * scale
        v = (vec3.dot(d, ti.Vector([light[6], light[7], light[8]])) + extent) * scale
        return u, v, vec3.dot(d, ti.Vector([light[9], light[10], light[11]])) + 2.0 * extent

    @ti.kernel
    def shadow_map(
        self,
        points: ti.types.ndarray(),
        nodes: ti.i32,
        light: ti.types.ndarray(),
        node_opacity: ti.f32,
        stride: ti.i32,
    ):
        """The deep opacity map of this frame: cleared, depth0, the children's opacity into its layers,
        blurred (one launch: each loop finishes before the next starts). stride: every stride-th child
        makes the map, adding stride times its own (SHADOW_STRIDE, or fewer children a guide has)."""
        self.shadow_clear()
        self.shadow_depth(points, nodes, light, stride)
        self.shadow_opacity(points, nodes, light, node_opacity, stride)
        self.shadow_blur()
        self.shadow_fill()

    @ti.func
    def shadow_fill(self):
        """A texel no node fell in takes the nearest depth0 of its eight neighbours, so the opacity the
        blur spread into it is read (a shadow's soft edge): `filled`, the map the frame reads."""
        last = self.shadow_size - 1
        for i, j in self.depth0:
            nearest = self.depth0[i, j]
            if nearest == EMPTY_DEPTH:
                for di, dj in ti.ndrange((-1, 2), (-1, 2)):
                    nearest = ti.min(
                        nearest, self.depth0[ti.min(ti.max(i + di, 0), last), ti.min(ti.max(j + dj, 0), last)]
                    )
            self.filled[i, j] = nearest

    @ti.func
    def shadow_clear(self):
        for i, j in self.depth0:
            self.depth0[i, j] = EMPTY_DEPTH
            for layer in ti.static(range(LAYERS)):
                self.opacity[i, j, layer] = 0

    @ti.func
    def shadow_texel(self, points: ti.template(), nodes, light: ti.template(), stride, c, k):
        """(texel i, j, depth m) in the light's map of node k of child stride * c."""
        n = (c * stride) * nodes + k
        u, v, d = self.light_coords(light, ti.Vector([points[n, 0], points[n, 1], points[n, 2]]))
        return ti.cast(ti.floor(u), ti.i32), ti.cast(ti.floor(v), ti.i32), d

    @ti.func
    def shadow_depth(self, points: ti.template(), nodes, light: ti.template(), stride):
        """depth0 = the nearest child node's depth per texel (float bits: depths are positive), over the
        children the opacity is made of (dense enough that every texel the hair covers has one)."""
        for c in range(self.shadow_children(points, nodes, stride)):
            for k in range(nodes):
                i, j, d = self.shadow_texel(points, nodes, light, stride, c, k)
                if 0 <= i < self.shadow_size and 0 <= j < self.shadow_size:
                    bits = ti.bit_cast(ti.cast(ti.max(d, 0.0), ti.f32), ti.i32)  # f32 bits at any precision
                    if bits < self.depth0[i, j]:  # most nodes are behind: skip their atomic
                        ti.atomic_min(self.depth0[i, j], bits)

    @ti.func
    def shadow_children(self, points: ti.template(), nodes, stride):
        """How many children the map is made of: every stride-th from the first (all of each)."""
        return (points.shape[0] // nodes + stride - 1) // stride

    @ti.func
    def shadow_opacity(self, points: ti.template(), nodes, light: ti.template(), node_opacity, stride):
        """Each node's opacity into its layer of its texel (fixed point); layer 0 starts at depth0. Every
        stride-th child stands for the children beside it (it adds stride times its own)."""
        layer_depth = light[13]
        amount = ti.cast(stride * node_opacity * OPACITY_SCALE + 0.5, ti.i32)
        for c in range(self.shadow_children(points, nodes, stride)):
            for k in range(nodes):
                i, j, d = self.shadow_texel(points, nodes, light, stride, c, k)
                if 0 <= i < self.shadow_size and 0 <= j < self.shadow_size:
                    gap = d - ti.bit_cast(self.depth0[i, j], ti.f32)
                    layer = 2
                    if gap < layer_depth:
                        layer = 0
                    elif gap < 3.0 * layer_depth:
                        layer = 1
                    ti.atomic_add(self.opacity[i, j, layer], amount)

    @ti.func
    def shadow_blur(self):
        """The layers filtered by the tent [1, 2, 1] / 4 across and then down (integer arithmetic):
        a strand's shadow is a soft line, not the stairs of the texels it fell in."""
        self.shadow_tent(self.opacity, self.blurred, 1, 0)
        self.shadow_tent(self.blurred, self.opacity, 0, 1)

    @ti.func
    def shadow_tent(self, src: ti.template(), dst: ti.template(), di: ti.template(), dj: ti.template()):
        """dst = src filtered by [1, 2, 1] / 4 along (di, dj), rounded, edges clamped; a texel's three
        layers a thread (a third of the loop's own cost)."""
        last = self.shadow_size - 1
        for i, j in self.depth0:
            i0, i1, j0, j1 = ti.max(i - di, 0), ti.min(i + di, last), ti.max(j - dj, 0), ti.min(j + dj, last)
            for layer in ti.static(range(LAYERS)):
                dst[i, j, layer] = (src[i0, j0, layer] + 2 * src[i, j, layer] + src[i1, j1, layer] + 2) // 4

    @ti.func
    def optical_depth(self, light: ti.template(), x):
        """The deep opacity map's optical depth in front of x (bilinear over texels)."""
        u, v, d = self.light_coords(light, x)
        layer_depth = light[13]
        i0, j0 = ti.cast(ti.floor(u - 0.5), ti.i32), ti.cast(ti.floor(v - 0.5), ti.i32)
        fu, fv = u - 0.5 - i0, v - 0.5 - j0
        total = 0.0
        for tap in range(4):
            di, dj = tap >> 1, tap & 1
            i, j = i0 + di, j0 + dj
            if 0 <= i < self.shadow_size and 0 <= j < self.shadow_size:
                gap = d - ti.bit_cast(self.filled[i, j], ti.f32)
                if gap > 0.0:
                    a0 = ti.cast(self.opacity[i, j, 0], ti.f32)
                    a1 = ti.cast(self.opacity[i, j, 1], ti.f32)
                    a2 = ti.cast(self.opacity[i, j, 2], ti.f32)
                    sum_ = a0 * ti.min(gap / layer_depth, 1.0)
                    if gap > layer_depth:
                        sum_ += a1 * ti.min((gap - layer_depth) / (2.0 * layer_depth), 1.0)
                    if gap > 3.0 * layer_depth:
                        sum_ += a2 * ti.min((gap - 3.0 * layer_depth) / (4.0 * layer_depth), 1.0)
                    w = (fu if di else 1.0 - fu) * (fv if dj else 1.0 - fv)
                    total += w * sum_
        return total / OPACITY_SCALE

    @ti.func
    def light_through(self, light: ti.template(), head: ti.template(), x, by_hair, by_head):
        """Transmittance of the key light to x: the hair's exp(-optical depth) when by_hair, and 0
        behind the head when by_head (not for the head's own skin, whose wrap lighting is its
        self-shadow)."""
        s = 1.0
        if by_hair:
            s = ti.exp(-self.optical_depth(light, x))
        if by_head:
            to_light = -ti.Vector([light[9], light[10], light[11]])
            r = x - ti.Vector([head[0], head[1], head[2]])
            along = vec3.dot(r, to_light)
            if along < 0.0 and vec3.dot(r, r) - along * along < head[3] * head[3] * 0.98:
                s = 0.0  # the ray to the light passes through the head
        return s

    # ------------------------------------------------------------------ 3. visibility
    def visibility(self, points, nodes: int, cam, head) -> None:
        """The frame's visibility pass (3. in the module docstring) into vis, emptied first unless the
        last resolve left it so."""
        self._visibility(points, nodes, cam, head, int(not self.vis_empty))
        self.vis_empty = False

    @ti.kernel
    def _visibility(
        self,
        points: ti.types.ndarray(),
        nodes: ti.i32,
        cam: ti.types.ndarray(),
        head: ti.types.ndarray(),
        clear: ti.i32,
    ):
        if clear:
            self.visibility_clear()
        self.visibility_walk(points, nodes, cam, head)

    @ti.func
    def visibility_walk(self, points: ti.template(), nodes, cam: ti.template(), head: ti.template()):
        """Each segment's samples, one a pixel along it (a strand is thinner than a pixel: it covers one
        subpixel in ss of each pixel it crosses), into their subpixels: atomic min of
        (depth bits << 32 | segment), segment = c (nodes - 1) + k. A thread walks a child, projecting
        each node once. A segment whose ends are both hidden by the head is skipped: the head and
        the space it hides from the eye are convex together, so all of it is hidden."""
        ss = ti.static(self.ss)
        eye = ti.Vector([cam[0], cam[1], cam[2]])
        centre = ti.Vector([head[0], head[1], head[2]])
        w, h = self.width * ss, self.height * ss
        for c in range(points.shape[0] // nodes):
            n = c * nodes
            a = ti.Vector([points[n, 0], points[n, 1], points[n, 2]])
            ax, ay, az, _scale = camera_project(cam, a)
            ax, ay = ax * ss, ay * ss
            a_hidden = behind_sphere(eye, centre, head[3], a)
            for k in range(nodes - 1):
                b = ti.Vector([points[n + k + 1, 0], points[n + k + 1, 1], points[n + k + 1, 2]])
                bx, by, bz, _scale_b = camera_project(cam, b)
                bx, by = bx * ss, by * ss
                b_hidden = behind_sphere(eye, centre, head[3], b)
                inside = ti.max(ax, bx) >= 0.0 and ti.min(ax, bx) < w and ti.max(ay, by) >= 0.0 and ti.min(ay, by) < h
                if az >= cam[16] and bz >= cam[16] and inside and not (a_hidden and b_hidden):
                    steps = ti.min(ti.cast(ti.max(ti.abs(bx - ax), ti.abs(by - ay)) / ss, ti.i32) + 1, 4096)
                    # the samples at u = (step + 0.5) / steps, walked by increments
                    du = 1.0 / steps
                    x, y, z = ax + 0.5 * du * (bx - ax), ay + 0.5 * du * (by - ay), az + 0.5 * du * (bz - az)
                    sx, sy, sz = du * (bx - ax), du * (by - ay), du * (bz - az)
                    low = ti.cast(c * (nodes - 1) + k, ti.i64)
                    for _sample in range(steps):
                        if 0.0 <= x < w and 0.0 <= y < h:
                            i, j = ti.cast(x, ti.i32), ti.cast(y, ti.i32)  # x, y >= 0: the cast is the floor
                            key = (ti.cast(ti.bit_cast(ti.cast(z, ti.f32), ti.i32), ti.i64) << 32) | low
                            if key < self.vis[i, j]:  # most samples are hidden: skip their atomic
                                ti.atomic_min(self.vis[i, j], key)
                        x, y, z = x + sx, y + sy, z + sz
                ax, ay, az, a_hidden = bx, by, bz, b_hidden

    @ti.func
    def visibility_clear(self):
        """vis all NO_HIT (a loop inside a test: on one thread; a new buffer's first frame only)."""
        for i, j in ti.ndrange(self.vis.shape[0], self.vis.shape[1]):
            self.vis[i, j] = ti.i64(NO_HIT)

    # ------------------------------------------------------------------ 4. resolve
    @ti.func
    def shade_hair(
        self,
        points: ti.template(),
        nodes,
        seg,
        cam: ti.template(),
        light: ti.template(),
        head: ti.template(),
        colors: ti.template(),
        tints: ti.template(),
        shade: ti.template(),
        shadows,
    ):
        """Linear RGB of segment seg at its midpoint (see the module docstring)."""
        c, k = seg // (nodes - 1), seg % (nodes - 1)
        n = c * nodes + k
        a = ti.Vector([points[n, 0], points[n, 1], points[n, 2]])
        b = ti.Vector([points[n + 1, 0], points[n + 1, 1], points[n + 1, 2]])
        x = 0.5 * (a + b)
        tangent = vec3.normalized(b - a, 1e-12)
        to_light = -ti.Vector([light[9], light[10], light[11]])
        to_eye = vec3.normalized(ti.Vector([cam[0], cam[1], cam[2]]) - x, 1e-12)
        half = vec3.normalized(to_light + to_eye, 1e-12)
        t = (k + 0.5) / (nodes - 1)
        root = ti.Vector([colors[0], colors[1], colors[2]])
        tip = ti.Vector([colors[3], colors[4], colors[5]])
        base = (root + t * (tip - root)) * tints[c]
        s = self.light_through(light, head, x, shadows, shadows)
        tl = vec3.dot(tangent, to_light)
        diffuse = ti.sqrt(ti.max(1.0 - tl * tl, 0.0))
        sin_h = ti.min(ti.max(vec3.dot(tangent, half), -1.0), 1.0)
        cos_h = ti.sqrt(1.0 - sin_h * sin_h)
        # cos(theta - alpha) = cos theta cos alpha + sin theta sin alpha
        r_lobe = ti.max(cos_h * ti.cos(-ALPHA_R) + sin_h * ti.sin(-ALPHA_R), 0.0) ** shade[3]
        trt_lobe = ti.max(cos_h * ti.cos(1.5 * ALPHA_R) + sin_h * ti.sin(1.5 * ALPHA_R), 0.0) ** shade[5]
        intensity = shade[0]
        ambient = shade[1] * (AMBIENT_FLOOR + (1.0 - AMBIENT_FLOOR) * s)
        return base * (ambient + diffuse * s * intensity) + (s * intensity) * (
            shade[2] * r_lobe + shade[4] * trt_lobe * base
        )

    @ti.func
    def head_hit(self, cam: ti.template(), head: ti.template(), px, py):
        """The nearest of the head sphere, the neck (a capsule below it) and the shoulders (an
        ellipsoid) under pixel (px, py): (depth along the camera's forward axis in m, -1 where the
        ray misses all; the hit point; the unit normal; 1 on the head, 0 on the neck, -1 on the
        shoulders; the ray's least distance (m) from any of their outlines). Each is traced only in
        its box on screen (head[15:19], head[19:23], head[23:27])."""
        eye = ti.Vector([cam[0], cam[1], cam[2]])
        forward = ti.Vector([cam[9], cam[10], cam[11]])
        ray = (
            forward
            + ((px - cam[13]) / cam[12]) * ti.Vector([cam[3], cam[4], cam[5]])
            + ((py - cam[14]) / cam[12]) * ti.Vector([cam[6], cam[7], cam[8]])
        )
        ray_len = vec3.norm(ray)
        rd = ray / ray_len
        centre = ti.Vector([head[0], head[1], head[2]])
        radius = head[3]
        best, hit, normal, on_head, margin = 1e30, centre, ti.Vector([0.0, 1.0, 0.0]), 0.0, 1e30
        if in_box(head, 15, px, py):
            oc = eye - centre
            b = vec3.dot(oc, rd)
            disc = b * b - (vec3.dot(oc, oc) - radius * radius)
            margin = ti.abs(ti.sqrt(ti.max(vec3.dot(oc, oc) - b * b, 0.0)) - radius)
            if disc > 0.0:
                t = -b - ti.sqrt(disc)
                if t > 0.0:
                    best, on_head = t, 1.0
                    hit = eye + t * rd
                    normal = (hit - centre) / radius
        if in_box(head, 19, px, py):  # the neck: a capsule from pa down to pb (Quilez's ray-capsule test)
            pa = centre + radius * ti.Vector([0.0, -NECK_TOP, -NECK_BACK])
            pb = centre + radius * ti.Vector([0.0, -NECK_BOTTOM, -NECK_BACK])
            neck = NECK_RADIUS * radius
            ba, oa = pb - pa, eye - pa
            baba, bard, baoa = vec3.dot(ba, ba), vec3.dot(ba, rd), vec3.dot(ba, oa)
            qa = baba - bard * bard
            qb = baba * vec3.dot(rd, oa) - baoa * bard
            qc = baba * vec3.dot(oa, oa) - baoa * baoa - neck * neck * baba
            h = qb * qb - qa * qc
            across = vec3.cross(rd, ba)  # the ray's distance from the neck's axis (a line: its ends are hidden)
            if vec3.norm_sqr(across) > 1e-12:
                margin = ti.min(margin, ti.abs(ti.abs(vec3.dot(oa, across)) / vec3.norm(across) - neck))
            if h >= 0.0 and qa > 1e-12:
                t = (-qb - ti.sqrt(h)) / qa
                y = baoa + t * bard
                if 0.0 < y < baba and 0.0 < t < best:  # the side; its caps are hidden in the head and below
                    best, on_head = t, 0.0
                    hit = eye + t * rd
                    axis = pa + (y / baba) * ba
                    normal = (hit - axis) / neck
        if in_box(head, 23, px, py):  # the shoulders: an ellipsoid of cloth, scaled to a unit sphere
            semi = radius * ti.Vector([TORSO[3], TORSO[4], TORSO[5]])
            o = (eye - centre - radius * ti.Vector([TORSO[0], TORSO[1], TORSO[2]])) / semi
            d = rd / semi
            qa, qb, qc = vec3.dot(d, d), vec3.dot(o, d), vec3.dot(o, o) - 1.0
            h = qb * qb - qa * qc
            closest = ti.sqrt(ti.max(vec3.dot(o, o) - qb * qb / qa, 0.0))  # the scaled ray's from the centre
            margin = ti.min(margin, ti.abs(closest - 1.0) * ti.min(semi[0], ti.min(semi[1], semi[2])))
            if h > 0.0:
                t = (-qb - ti.sqrt(h)) / qa
                if 0.0 < t < best:
                    best, on_head = t, -1.0
                    hit = eye + t * rd
                    normal = vec3.normalized((o + t * d) / semi, 1e-12)
        depth = -1.0
        if best < 1e29:
            depth = best / ray_len  # forward . ray = 1: depth = t |ray|^-1 along rd's unit length
        return depth, hit, normal, on_head, margin

    @ti.func
    def shade_skin(
        self,
        head: ti.template(),
        light: ti.template(),
        x,
        normal,
        on_head,
        skin: ti.template(),
        shade: ti.template(),
        face: ti.template(),
        shadows,
    ):
        """Linear RGB of the head, neck or shoulders' cloth (on_head 1, 0, -1) at surface point x of
        unit normal `normal` (see the module docstring); the face cue and scalp on the head."""
        to_light = -ti.Vector([light[9], light[10], light[11]])
        # the dark cloth shows no hair shadow worth a lookup: only the head's
        s = self.light_through(light, head, x + 0.002 * normal, shadows and on_head >= 0.0, shadows and on_head <= 0.0)
        wrap = ti.max((vec3.dot(normal, to_light) + SKIN_WRAP) / (1.0 + SKIN_WRAP), 0.0)
        albedo = ti.Vector([skin[0], skin[1], skin[2]])
        if on_head < 0.0:
            albedo = ti.Vector(CLOTH)
        elif on_head == 0.0:
            albedo *= 0.8  # the neck: in the head's and the hair's shade more than the light shows
        if on_head > 0.0:
            # the face cue: features are ellipses in (longitude, latitude) of the head's own frame
            across = head[4] * normal[0] - head[5] * normal[2]  # the head's turn (cos, sin) undone
            ahead = head[5] * normal[0] + head[4] * normal[2]
            longitude, latitude = ti.atan2(across, ahead), ti.asin(ti.min(ti.max(normal[1], -1.0), 1.0))
            # the scalp under the roots takes the roots' colour, so the crown reads as hair between strands
            cap = across * head[11] + normal[1] * head[12] + ahead * head[13]
            scalp = ti.min(ti.max((cap - head[14]) / SCALP_EDGE, 0.0), 1.0)
            combed = 0.88 + 0.12 * ti.sin(SCALP_LINES * across + 3.0 * ti.sin(9.0 * ahead))  # combed back
            albedo += scalp * (combed * ti.Vector([skin[3], skin[4], skin[5]]) - albedo)
            for f in range(face.shape[0]):
                du = (longitude - face[f, 0]) / face[f, 2]
                dv = (latitude - face[f, 1]) / face[f, 3]
                inside = ti.max(0.0, ti.min(1.0, (1.0 - (du * du + dv * dv)) * 3.0))  # soft-edged
                albedo *= 1.0 + inside * (ti.Vector([face[f, 4], face[f, 5], face[f, 6]]) - 1.0)
        return albedo * (shade[1] + shade[0] * wrap * s)

    @ti.func
    def mark_seen(self, seen: ti.template()):
        """seen[segment] = 1 for every segment some subpixel shows (writes of one value: no race)."""
        for i, j in self.vis:
            key = self.vis[i, j]
            if key != ti.i64(NO_HIT):
                seen[ti.cast(key & ti.i64(0xFFFFFFFF), ti.i32)] = ti.u8(1)

    @ti.kernel
    def shade_seen(
        self,
        seen: ti.types.ndarray(),
        shaded: ti.types.ndarray(),
        points: ti.types.ndarray(),
        nodes: ti.i32,
        cam: ti.types.ndarray(),
        light: ti.types.ndarray(),
        head: ti.types.ndarray(),
        colors: ti.types.ndarray(),
        tints: ti.types.ndarray(),
        shade: ti.types.ndarray(),
        shadows: ti.i32,
    ):
        """shaded[segment] = its linear RGB, for the segments some subpixel shows (each once, however
        many pixels show it); seen goes back to 0 for the next frame."""
        self.mark_seen(seen)
        for seg in range(seen.shape[0]):
            if seen[seg] != 0:
                c = self.shade_hair(points, nodes, seg, cam, light, head, colors, tints, shade, shadows)
                shaded[seg, 0], shaded[seg, 1], shaded[seg, 2] = c[0], c[1], c[2]
                seen[seg] = ti.u8(0)

    def resolve(self, hdr, shaded, cam, light, head, skin, shade, face, shadows: int) -> None:
        """The frame's resolve (4. in the module docstring) into hdr; it leaves vis empty for the next frame."""
        self._resolve(hdr, shaded, cam, light, head, skin, shade, face, shadows)
        self.vis_empty = True

    @ti.kernel
    def _resolve(
        self,
        hdr: ti.template(),
        shaded: ti.types.ndarray(),
        cam: ti.types.ndarray(),
        light: ti.types.ndarray(),
        head: ti.types.ndarray(),
        skin: ti.types.ndarray(),
        shade: ti.types.ndarray(),
        face: ti.types.ndarray(),
        shadows: ti.i32,
    ):
        """Each pixel: the mean of its subpixels' nearer hair (its segment's shaded colour) or body,
        the background elsewhere. The body is traced once at the pixel's centre, and at every
        subpixel only where an outline passes within half a pixel of it (head[10]: pixels per metre
        at the head). Each subpixel read is emptied (NO_HIT) for the next frame's visibility."""
        ss = ti.static(self.ss)
        for i, j in hdr:
            total = ti.Vector([0.0, 0.0, 0.0])
            covered = 0
            in_body_box = head[6] <= i <= head[7] and head[8] <= j <= head[9]  # within the body's box on screen
            body_depth, body, uniform = -1.0, ti.Vector([0.0, 0.0, 0.0]), True
            # sub = -1 is the pixel's centre, then its subpixels: one (unrolled-free) loop keeps one
            # inlined copy of the tracing and the skin shading, which are most of the kernel's compile time
            for sub in range(-1, ss * ss):
                si, sj = sub // ss, sub % ss
                key, hair_depth = ti.i64(NO_HIT), 1e30
                if sub >= 0:
                    key = self.vis[i * ss + si, j * ss + sj]
                    if key != ti.i64(NO_HIT):
                        hair_depth = ti.bit_cast(ti.cast(key >> 32, ti.i32), ti.f32)
                        self.vis[i * ss + si, j * ss + sj] = ti.i64(NO_HIT)
                depth, colour = body_depth, body
                if in_body_box and (sub < 0 or not uniform):  # the centre, or a subpixel an outline crosses
                    px, py = i + 0.5, j + 0.5
                    if sub >= 0:
                        px, py = i + (si + 0.5) / ss, j + (sj + 0.5) / ss
                    depth, hit, normal, on_head, margin = self.head_hit(cam, head, px, py)
                    if sub < 0:
                        uniform = margin * head[10] > 0.5
                    if depth > 0.0 and ((sub < 0 and uniform) or (sub >= 0 and depth < hair_depth)):
                        colour = self.shade_skin(head, light, hit, normal, on_head, skin, shade, face, shadows)
                    if sub < 0:
                        body_depth, body = depth, colour
                if sub >= 0:
                    if depth > 0.0 and depth < hair_depth:
                        total += colour
                        covered += 1
                    elif key != ti.i64(NO_HIT):
                        seg = ti.cast(key & ti.i64(0xFFFFFFFF), ti.i32)
                        total += ti.Vector([shaded[seg, 0], shaded[seg, 1], shaded[seg, 2]])
                        covered += 1
            if covered > 0:
                hdr[i, j] = (total + (ss * ss - covered) * hdr[i, j]) / (ss * ss)


@ti.func
def behind_sphere(eye, centre, radius, p):
    """Whether the sphere hides p from the eye: the ray meets it nearer than p (a hair's width short of
    its surface, so strands lying on it stay seen)."""
    ray = p - eye
    distance2 = vec3.norm_sqr(ray)
    oc = centre - eye
    along = vec3.dot(oc, ray)  # |ray| times the distance along the ray to the centre's nearest point
    r = 0.995 * radius
    miss2 = vec3.norm_sqr(oc) * distance2 - along * along  # |ray|^2 times the ray's distance from the centre, squared
    hidden = False
    if along > 0.0 and miss2 < r * r * distance2:
        near = along - ti.sqrt(ti.max(r * r * distance2 - miss2, 0.0))  # |ray| times the distance to the sphere
        hidden = near < distance2
    return hidden


@ti.func
def in_box(values: ti.template(), at: ti.template(), px, py):
    """Whether pixel position (px, py) lies in the box (i0, i1, j0, j1) at values[at:at + 4]."""
    return values[at] <= px <= values[at + 1] and values[at + 2] <= py <= values[at + 3]
