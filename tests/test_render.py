"""The renderer: energy conservation, projection, opaque visibility, tone mapping, files, goldens."""

import dataclasses
import math

import imageio.v3 as iio
import numpy as np
import pytest
from PIL import Image

import fx
import render
from render import palette, writers
from render.post import aces_exact, srgb_exact, srgb_to_linear
from render.renderer import NO_BACKDROP

W = H = 128
BLACK = render.Look(tonemap="clamp", dither=False)
CAMERA = render.Camera(eye=(0, 0, 5), target=(0, 0, 0), fov=90)  # f = H / 2 px, z = 5 at the origin


def scene_of(pool, layers, camera=CAMERA, look=BLACK):
    """(a scene that steps the pool, a view of the layers): what Renderer.render takes."""
    sim = fx.Simulation(pool, forces=[], dt=1 / 30)
    return fx.Scene([sim], fps=30), render.View(layers, camera, look)


def drawn_energy(scene_and_view, size=(W, H)):
    renderer = render.Renderer(*size)
    renderer.render(*scene_and_view)
    return renderer.raster.energy(), renderer


def pool(pos, vel=None, columns=()):
    pos = np.asarray(pos, dtype=float)
    p = fx.Particles(capacity=len(pos), columns=columns)
    p.add(pos=pos, vel=np.zeros_like(pos) if vel is None else vel)
    return p


# ------------------------------------------------------------------ energy conservation


@pytest.mark.parametrize("size", [0.001, 0.01, 0.05, 0.15], ids=["sub-pixel", "0.26px", "1.3px", "3.8px"])
def test_interior_points_add_exactly_their_energy(size):
    rng = np.random.default_rng(0)
    p = pool(rng.uniform(-2, 2, (500, 3)) * [1, 1, 0.2])
    color = (0.5, 1.0, 0.25)
    energy, _ = drawn_energy(
        scene_of(p, [render.Points(p, color=color, energy=2.0, radius=size)]),
    )
    expected = 500 * 2.0 * sum(color) * (H / 512) ** 2
    assert energy == pytest.approx(expected, rel=1e-5)


def test_a_streak_and_a_point_of_the_same_energy_have_the_same_total():
    p = pool([[0.3, -0.2, 0]], vel=[[30.0, 12.0, 0]])  # a 2 m streak over half a frame at 30 fps
    streak, renderer = drawn_energy(scene_of(p, [render.Streaks(p, energy=5.0, radius=0.02)]))
    point, _ = drawn_energy(scene_of(p, [render.Points(p, energy=5.0, radius=0.02)]))
    assert streak == pytest.approx(point, rel=1e-5)
    lit = renderer.raster.hdr.to_numpy().sum(axis=2) > 0
    assert lit.sum() > 10  # a 7 px streak, where the dot lights 4 pixels


def test_falloff_dims_points_beyond_its_distance_by_the_inverse_square():
    # the camera is at z = 5 looking down -z: depths 3 (inside the falloff of 4 m) and 8 (beyond it)
    near, far = pool([[0.0, 0.0, 2.0]]), pool([[0.0, 0.0, -3.0]])
    energies = [
        drawn_energy(scene_of(p, [render.Points(p, energy=1.0, radius=0.01, falloff=4.0)]))[0] for p in (near, far)
    ]
    unlit = drawn_energy(scene_of(far, [render.Points(far, energy=1.0, radius=0.01)]))[0]
    assert energies[0] == pytest.approx(unlit, rel=1e-6)
    assert energies[1] == pytest.approx(unlit * (4.0 / 8.0) ** 2, rel=1e-5)


@pytest.mark.parametrize(
    "kind, nearest, size",
    [("points", True, 0.01), ("points", False, 0.01), ("points", False, 0.06), ("streaks", False, 0.01)],
    ids=["nearest", "bilinear", "gaussian", "streaks"],
)
def test_a_one_colour_layer_splats_one_channel_to_the_same_image(kind, nearest, size):
    # many particles of one colour splat a weight and multiply it by the colour once per pixel;
    # the image is the three-channel one up to float rounding, and the weight buffer is left zero
    rng = np.random.default_rng(1)
    p = pool(rng.uniform(-3, 3, (3000, 3)) * [1, 1, 0.5], vel=rng.normal(0, 8, (3000, 3)))
    raster = render.Renderer(W, H).raster
    cam = CAMERA.packed(W, H)
    color = np.array([1.0, 0.5, 0.2], np.float32)
    images = {}
    for threshold in (float("inf"), 0.0):  # never, always
        raster.MONO_PARTICLES_PER_PIXEL = threshold
        raster.clear(np.zeros(6, np.float32), False, NO_BACKDROP, False)
        raster.points(
            p,
            cam,
            color=color,
            energy=2.0,
            radius=size,
            shutter=0.5 / 30,
            streak=kind == "streaks",
            nearest=nearest,
            falloff=4.0,
        )
        images[threshold] = raster.hdr.to_numpy()
    three, one = images[float("inf")], images[0.0]
    assert three.sum() > 1000
    np.testing.assert_allclose(one, three, rtol=1e-5, atol=1e-6 * three.max())
    assert not raster.weight.to_numpy().any()


def test_the_one_channel_path_is_taken_from_an_eighth_of_a_particle_per_pixel():
    raster = render.Renderer(W, H).raster
    cam, white = CAMERA.packed(W, H), np.ones(3, np.float32)
    few, many = (pool(np.zeros((n, 3))) for n in (W * H // 8 - 1, W * H // 8))
    raster.points(few, cam, color=white, energy=1.0, radius=0.01, shutter=0.0, streak=False, nearest=True, falloff=0.0)
    assert raster.weight is None
    raster.points(many, cam, color=white, energy=1.0, radius=0.01, shutter=0.0, streak=False, nearest=True, falloff=0.0)
    assert raster.weight is not None


def test_strands_add_radiance_times_length_times_width():
    nodes = 6
    pos = np.stack([np.linspace(-1.5, 1.2, nodes), 0.4 * np.sin(np.linspace(0, 3, nodes)), np.zeros(nodes)], axis=1)
    p = pool(np.concatenate([pos, pos + [0, -1.0, 0]]))
    layer = render.Strands(p, nodes=nodes, width=0.03, root_color=(1, 0.5, 0.2), tip_color=(0.2, 0.4, 1), energy=0.5)
    energy, _ = drawn_energy(scene_of(p, [layer]))
    px, py, _, ppu, _ = CAMERA.project(p.state()["pos"], W, H)
    expected = 0.0
    for s in range(2):
        for k in range(nodes - 1):
            a, b = s * nodes + k, s * nodes + k + 1
            u = (k + 0.5) / (nodes - 1)
            color = (1 - u) * np.array(layer.root_color) + u * np.array(layer.tip_color)
            width = 0.03 * 0.5 * (ppu[a] + ppu[b])  # 0.384 px: drawn 1 px wide, dimmed by the ratio
            expected += 0.5 * color.sum() * width * math.hypot(px[b] - px[a], py[b] - py[a])
    assert energy == pytest.approx(expected, rel=1e-5)


def test_points_behind_the_camera_are_culled():
    p = pool([[0, 0, 6.0], [0, 0, 4.96]])  # behind the eye, and in front of it but nearer than `near`
    energy, _ = drawn_energy(scene_of(p, [render.Points(p, radius=0.01)]))
    assert energy == 0.0


# ------------------------------------------------------------------ projection


def test_perspective_projection_of_known_points():
    # fov 90 at 128 px: f = 64 px; (1, 0.5, 0) seen from z = 5: (64 + 64/5, 64 + 32/5), ppu 12.8
    px, py, z, ppu, visible = CAMERA.project([[1, 0.5, 0], [0, 0, -5], [0, 0, 6]], W, H)
    np.testing.assert_allclose(px[:2], [64 + 12.8, 64])
    np.testing.assert_allclose(py[:2], [64 + 6.4, 64])
    np.testing.assert_allclose(z, [5, 10, -1])
    np.testing.assert_allclose(ppu[:2], [12.8, 6.4])
    assert visible.tolist() == [True, True, False]


def test_orthographic_projection_of_known_points():
    camera = render.Camera(eye=(0, 0, 5), target=(0, 0, 0), kind="orthographic", height=4.0)  # 32 px per m
    px, py, z, ppu, visible = camera.project([[1, 0.5, 0], [1, 0.5, -20]], W, H)
    np.testing.assert_allclose(px, [96, 96])
    np.testing.assert_allclose(py, [80, 80])
    np.testing.assert_allclose(ppu, [32, 32])


def test_the_kernels_put_a_point_where_the_camera_projects_it():
    p = pool([[1.0, 0.5, 0.0]])
    _, renderer = drawn_energy(scene_of(p, [render.Points(p, energy=10.0, radius=0.001)]))
    hdr = renderer.raster.hdr.to_numpy().sum(axis=2)  # indexed [i, j], j up
    i, j = np.meshgrid(np.arange(W) + 0.5, np.arange(H) + 0.5, indexing="ij")
    centroid = (hdr * i).sum() / hdr.sum(), (hdr * j).sum() / hdr.sum()
    np.testing.assert_allclose(centroid, (76.8, 70.4), atol=1e-4)


def test_a_camera_path_interpolates_its_keyframes():
    a = render.Camera(eye=(0, 0, 5), target=(0, 0, 0), fov=40)
    b = render.Camera(eye=(2, 0, 5), target=(0, 0, 0), fov=60)
    path = render.CameraPath(((0.0, a), (2.0, b)))
    middle = path.at(1.0)
    assert middle.eye == pytest.approx((1, 0, 5)) and middle.fov == pytest.approx(50)
    assert path.at(-1.0) == a and path.at(5.0) == b


# ------------------------------------------------------------------ opaque quads


def quad_scene(order):
    # two flakes facing the camera, overlapping; red at z = 0.5 (nearer), blue at z = 0
    items = [((0.0, 0.0, 0.5), (1.0, 0.0, 0.0)), ((0.5, 0.3, 0.0), (0.0, 0.0, 1.0))]
    items = [items[k] for k in order]
    p = fx.Particles(capacity=2, columns=["orientation", "color"])
    p.add(pos=[pos for pos, _ in items], color=[c for _, c in items])
    layer = render.Quads(p, extent=(1.2, 0.8), light=(0, 0, 1), ambient=0.2)
    return scene_of(p, [layer])


def test_the_nearer_quad_wins_whatever_the_order_and_runs_are_bit_identical():
    frames = [render.Renderer(W, H).render(*quad_scene(order)) for order in ((0, 1), (1, 0), (0, 1))]
    np.testing.assert_array_equal(frames[0], frames[1])
    np.testing.assert_array_equal(frames[0], frames[2])
    centre = frames[0][H // 2, W // 2]
    assert centre[0] > 200 and centre[2] == 0  # the red (nearer) flake, lit face-on
    corner_of_blue = frames[0][H - 1 - 71, 76]  # pixel (76, 71): inside blue, outside red
    assert corner_of_blue[2] > 200 and corner_of_blue[0] == 0


def test_quads_shade_by_their_normal_two_sided():
    p = fx.Particles(capacity=2, columns=["orientation", "color"])
    tilt = math.radians(60)
    p.add(
        pos=[[-1, 0, 0], [1, 0, 0]],
        color=(1, 1, 1),
        orientation=[[1, 0, 0, 0], [math.cos(tilt / 2), math.sin(tilt / 2), 0, 0]],
    )
    frame = render.Renderer(W, H).render(
        *scene_of(p, [render.Quads(p, extent=(0.8, 0.8), light=(0, 0, 1), ambient=0.0)])
    )
    face_on, tilted = frame[H // 2, W // 2 - 13, 0], frame[H // 2, W // 2 + 13, 0]
    # |n . l| = 1 and cos 60 = 0.5, encoded as sRGB
    assert face_on == 255 and tilted == round(255 * (1.055 * 0.5 ** (1 / 2.4) - 0.055))


# ------------------------------------------------------------------ tone mapping and sRGB


def encoded(values, tonemap="clamp", exposure=1.0):
    renderer = render.Renderer(len(values), 1)
    hdr = np.repeat(np.asarray(values, dtype=np.float32)[:, None, None], 3, axis=2)
    renderer.raster.hdr.from_numpy(hdr)
    look = render.Look(tonemap=tonemap, exposure=exposure, dither=False)
    return renderer.post.finish(renderer.raster.hdr, look)[0, :, 0]


@pytest.mark.parametrize("tonemap", ["aces", "reinhard", "clamp"])
def test_tone_maps_are_monotone(tonemap):
    ramp = np.geomspace(1e-4, 1e3, 256)
    out = encoded(ramp, tonemap).astype(int)
    assert np.all(np.diff(out) >= 0) and out[0] < 10 and out[-1] >= 250


def test_srgb_matches_the_standard_at_known_points():
    # IEC 61966-2-1: linear 0.0031308 -> 0.04045 (10.3 / 255); 0.0508761 -> 0.25 (63.75);
    # 0.5 -> 0.735357 (187.5); 1 -> 1; above 1 clamps
    out = encoded([0.0, 0.0031308, 0.0508761, 0.5, 1.0, 4.0])
    np.testing.assert_array_equal(out, [0, 10, 64, 188, 255, 255])
    np.testing.assert_allclose(srgb_to_linear([0.04045, 0.25, 0.735357]), [0.0031308, 0.0508761, 0.5], rtol=1e-4)


def test_aces_is_encoded_within_a_twentieth_of_a_level_of_the_exact_curve():
    # ACES and sRGB are one table: its levels are those of the exact chain in float64, where that is
    # not within 0.05 of a level of rounding the other way
    x = np.concatenate([np.linspace(0.0, 0.05, 2000), np.geomspace(0.05, 20.0, 2000)])
    exact = 255.0 * srgb_exact(aces_exact(x))
    out = encoded(x, "aces").astype(float)
    assert np.all(np.abs(out - exact) <= 0.55)
    assert out[-1] == 255 and out[0] == 0


def test_dither_changes_values_by_at_most_one_level_and_keeps_the_mean():
    renderer = render.Renderer(64, 64)
    renderer.raster.hdr.from_numpy(np.full((64, 64, 3), 0.02, np.float32))
    plain = renderer.post.finish(renderer.raster.hdr, render.Look(tonemap="clamp", dither=False)).astype(int)
    dithered = renderer.post.finish(renderer.raster.hdr, render.Look(tonemap="clamp", dither=True)).astype(int)
    assert np.abs(dithered - plain).max() <= 1 and len(np.unique(dithered)) == 2
    assert abs(dithered.mean() - plain.mean()) < 0.5


# ------------------------------------------------------------------ bloom


def reference_bloom(hdr, strength, threshold, levels=5):
    """hdr plus its bloom as the chain of one field per level computed it, in float32 NumPy: each level
    the 2 x 2 box filter of the one above (edges clamped; level 0 of the part of hdr above the
    threshold), then, coarsest first, each level plus the bilinear upsample of the one below."""
    f32 = np.float32

    def box(src, weigh):
        sw, sh = src.shape[:2]
        w, h = max(1, sw // 2), max(1, sh // 2)
        total = np.zeros((w, h, 3), f32)
        for di in (0, 1):
            for dj in (0, 1):
                rows, cols = np.minimum(2 * np.arange(w) + di, sw - 1), np.minimum(2 * np.arange(h) + dj, sh - 1)
                total += weigh(src[rows][:, cols])
        return f32(0.25) * total

    def soft_knee(c):
        lum = f32(0.2126) * c[..., 0] + f32(0.7152) * c[..., 1] + f32(0.0722) * c[..., 2]
        return c * (np.maximum(lum - f32(threshold), 0) / np.maximum(lum, f32(1e-6)))[..., None]

    def up_add(coarse, fine, gain):
        (cw, ch), (w, h) = coarse.shape[:2], fine.shape[:2]
        x = (np.arange(w, dtype=f32) + f32(0.5)) * f32(cw) / f32(w) - f32(0.5)
        y = (np.arange(h, dtype=f32) + f32(0.5)) * f32(ch) / f32(h) - f32(0.5)
        i0, j0 = np.floor(x).astype(int), np.floor(y).astype(int)
        fx, fy = (x - i0)[:, None, None], (y - j0)[None, :, None]
        value = np.zeros_like(fine)
        for di, wx in ((0, 1 - fx), (1, fx)):
            for dj, wy in ((0, 1 - fy), (1, fy)):
                value += wx * wy * coarse[np.clip(i0 + di, 0, cw - 1)][:, np.clip(j0 + dj, 0, ch - 1)]
        return fine + f32(gain) * value

    chain = [box(hdr, soft_knee)]
    for _ in range(levels - 1):
        chain.append(box(chain[-1], lambda c: c))
    up = chain[-1]
    for fine in reversed(chain[:-1]):
        up = up_add(up, fine, 1.0)
    return up_add(up, hdr, strength)


def laid_out_post(monkeypatch, size, backend=None, threads=None):
    """A Post whose loops are laid out as on `backend` with `threads` CPU threads (its kernels run on
    this process's backend whatever it is): the layout is the only thing those settings change."""
    config = fx.runtime.ensure_init()
    fake = dataclasses.replace(config, backend=backend or config.backend, cpu_threads=threads or config.cpu_threads)
    with monkeypatch.context() as patch:
        patch.setattr(fx.runtime, "ensure_init", lambda: fake)
        return render.post.Post(*size)


def sparks(size, seed=5):
    """Sparse bright sparks on dark, (W, H, 3) float32."""
    return (np.random.default_rng(seed).random((*size, 3)) ** 12 * 8).astype(np.float32)


@pytest.mark.parametrize("backend", [None, "cuda"], ids=["cpu-loops", "gpu-loops"])
@pytest.mark.parametrize(
    "size", [(512, 384), (320, 240), (128, 96), (75, 50)], ids=["default", "twice-each-level", "small", "odd"]
)
def test_bloom_in_one_field_is_the_per_level_chain(monkeypatch, size, backend):
    # (512, 384): every level half the one above, the small ones in the serial loop; (320, 240): level 4
    # is 10 x 7, not half of 20 x 15; (128, 96): every level in the serial loop; (75, 50): odd sizes,
    # the general upsample everywhere, also onto the frame. gpu-loops: every level a parallel loop of
    # one element (or a pair of texels) per iteration, as on a GPU
    image = sparks(size)
    renderer = render.Renderer(*size)
    post = laid_out_post(monkeypatch, size, backend)
    assert post.twice == (size != (75, 50))
    assert (post.first_small, post.threads is None) == {
        (None, (512, 384)): (1, False),
        (None, (320, 240)): (1, False),
        (None, (128, 96)): (0, False),
        (None, (75, 50)): (0, False),
    }.get((backend, size), (post.LEVELS, True))
    renderer.raster.hdr.from_numpy(image)
    look = render.Look(bloom=0.7, bloom_threshold=0.5, tonemap="clamp", dither=False)
    bloomed = post.bloomed(renderer.raster.hdr, look)
    expected = reference_bloom(image, 0.7, 0.5)
    assert np.abs(expected - image).max() > 0.05  # a visible glow
    np.testing.assert_allclose(bloomed, expected, rtol=1e-5, atol=1e-6 * expected.max())
    np.testing.assert_array_equal(renderer.raster.hdr.to_numpy(), image)  # hdr is read, never written
    # the frame the encode pass makes is that image, tone mapped
    frame = post.finish(renderer.raster.hdr, look).astype(int)
    renderer.raster.hdr.from_numpy(bloomed)
    plain = post.finish(renderer.raster.hdr, render.Look(tonemap="clamp", dither=False)).astype(int)
    assert np.abs(frame - plain).max() <= 1


def test_bloom_is_bit_identical_whatever_the_thread_count(monkeypatch):
    # the CPU loops are cut into pieces by thread count; every texel is still computed by the same
    # arithmetic, only by another thread: the bloom and the frame come out bit for bit the same
    size, look = (512, 384), render.Look(bloom=0.7, bloom_threshold=0.5)
    renderer = render.Renderer(*size)
    renderer.raster.hdr.from_numpy(sparks(size, seed=6))
    results = []
    for threads in (1, 3, 8, 64):
        post = laid_out_post(monkeypatch, size, threads=threads)
        results.append((post.bloomed(renderer.raster.hdr, look), post.finish(renderer.raster.hdr, look)))
    assert len({post.pieces(256, 192) for post in [laid_out_post(monkeypatch, size, threads=t) for t in (1, 64)]}) == 2
    for bloomed, frame in results[1:]:
        np.testing.assert_array_equal(bloomed, results[0][0])
        np.testing.assert_array_equal(frame, results[0][1])


# ------------------------------------------------------------------ files


def frames_of(count, w=16, h=8):
    return np.stack([np.full((h, w, 3), 20 * k, np.uint8) for k in range(count)])


def gif_delays(path):
    with Image.open(path) as gif:
        delays = []
        for k in range(gif.n_frames):
            gif.seek(k)
            delays.append(gif.info["duration"])
        return gif, delays


@pytest.mark.parametrize("fps", [24, 25, 30, 50, 10, 12.5])
def test_a_gif_keeps_time_at_any_frame_rate(tmp_path, fps):
    # GIF delays are whole 1/100 s: they alternate (30, 40, 30 ms at 30 fps) so that every frame
    # starts within 5 ms of k / fps and the whole lasts count / fps
    count = 60
    frames = np.stack([np.full((8, 16, 3), 4 * k, np.uint8) for k in range(count)])
    path = tmp_path / "a.gif"
    writers.write(path, frames, fps)
    gif, delays = gif_delays(path)
    assert gif.size == (16, 8) and gif.info["loop"] == 0 and len(delays) == count
    starts = np.concatenate([[0], np.cumsum(delays)])
    assert np.max(np.abs(starts - 1000 * np.arange(count + 1) / fps)) <= 5.0
    assert min(delays) >= 20
    np.testing.assert_array_equal(iio.imread(path, index=None)[3, ..., :3], frames[3])


def test_a_thirty_fps_gif_of_120_frames_lasts_four_seconds(tmp_path):
    path = tmp_path / "a.gif"
    writers.write(path, np.stack([np.full((8, 16, 3), k, np.uint8) for k in range(120)]), 30)
    assert sum(gif_delays(path)[1]) == 4000  # it was 120 x 30 ms = 3.6 s, 10 % fast


def test_above_fifty_fps_a_gif_leaves_frames_out_but_keeps_time(tmp_path):
    path = tmp_path / "a.gif"
    writers.write(path, np.stack([np.full((8, 16, 3), 2 * k, np.uint8) for k in range(120)]), 60)
    _, delays = gif_delays(path)
    assert sum(delays) == 2000 and min(delays) >= 20 and len(delays) < 120  # browsers slow delays under 20 ms


def test_identical_neighbouring_gif_frames_merge_and_keep_their_summed_time(tmp_path):
    frames = np.stack([np.full((8, 16, 3), 100 * (k // 3), np.uint8) for k in range(9)])  # 3 runs of 3
    path = tmp_path / "a.gif"
    writers.write(path, frames, 30)
    _, delays = gif_delays(path)
    assert len(delays) == 3 and sum(delays) == 300


def preset_frames(name, count=6, warm=30, size=(128, 96)):
    """`count` real frames of a preset at its defaults, after `warm` frames."""
    import effects

    effect = effects.build(name, seed=0)
    renderer = render.Renderer(*size)
    for _ in range(warm):
        effect.scene.advance()
    frames = []
    for _ in range(count):
        effect.scene.advance()
        frames.append(renderer.render(effect.scene, effect.view))
    return np.stack(frames)


def gif_frames(path):
    with Image.open(path) as gif:
        frames = []
        for k in range(gif.n_frames):
            gif.seek(k)
            frames.append(np.asarray(gif.convert("RGB")))
        return np.stack(frames)


@pytest.fixture(scope="module")
def real_frames():
    return {name: preset_frames(name) for name in ("fireworks", "dust", "hair")}


@pytest.mark.parametrize("name", ["fireworks", "dust", "hair"])
def test_a_gif_is_as_close_to_its_frames_as_pillows_palette_per_frame(tmp_path, real_frames, name):
    frames = real_frames[name]
    path = tmp_path / "a.gif"
    writers.write(path, frames, 30)
    ours = palette.psnr(frames, gif_frames(path))
    pillow = palette.psnr(
        frames, [np.asarray(Image.fromarray(f).convert("P", palette=Image.ADAPTIVE).convert("RGB")) for f in frames]
    )
    assert ours >= pillow - 0.5, (ours, pillow)


def test_the_same_frames_give_the_same_gif_bytes(tmp_path, real_frames):
    frames = real_frames["fireworks"]
    writers.write(tmp_path / "a.gif", frames, 30)
    writers.write(tmp_path / "b.gif", frames.copy(), 30)
    assert (tmp_path / "a.gif").read_bytes() == (tmp_path / "b.gif").read_bytes()


def test_repeated_real_frames_merge_into_one_gif_frame(tmp_path, real_frames):
    frames = real_frames["dust"][[0, 1, 1, 1, 2, 3, 3]]
    path = tmp_path / "a.gif"
    writers.write(path, frames, 30)
    _, delays = gif_delays(path)
    assert delays == [30, 100, 40, 60]  # the 7 frames start at 0, 30, 70, 100, 130, 170, 200 ms; the end: 230
    np.testing.assert_array_equal(gif_frames(path), gif_frames(path)[[0, 1, 2, 3]])


def test_a_gif_reads_back_as_its_paletted_frames_in_pillow_and_imageio(tmp_path):
    # a first frame of few colours has a palette of its own, the others share one; every frame
    # after the first changes part of the picture (so it is a box with transparent pixels)
    rng = np.random.default_rng(5)
    frames = np.zeros((5, 24, 40, 3), np.uint8)
    frames[0] = 10
    for k in range(1, 5):
        frames[k] = frames[k - 1] if k > 1 else rng.integers(0, 256, (24, 40, 3), np.uint8)
        frames[k, 3 * k : 3 * k + 6, 2:30] = rng.integers(0, 256, (6, 28, 3), np.uint8)
    path = tmp_path / "a.gif"
    writers.write(path, frames, 30)
    want = palette.rgb(*palette.quantize(frames))
    np.testing.assert_array_equal(gif_frames(path), want)
    np.testing.assert_array_equal(iio.imread(path, index=None)[..., :3], want)


def test_png_sequence_and_single_png(tmp_path):
    files = writers.write(tmp_path / "f.png", frames_of(3), 30)
    assert [f.name for f in files] == ["f_0000.png", "f_0001.png", "f_0002.png"]
    assert writers.write(tmp_path / "one.png", frames_of(1), 30)[0].name == "one.png"
    np.testing.assert_array_equal(iio.imread(files[2]), frames_of(3)[2])


def test_a_shorter_png_sequence_replaces_a_longer_one_whole(tmp_path):
    writers.write(tmp_path / "f.png", frames_of(5), 30)
    writers.write(tmp_path / "f.png", frames_of(2), 30)
    assert sorted(f.name for f in tmp_path.iterdir()) == ["f_0000.png", "f_0001.png"]


def test_bad_outputs_are_refused_before_anything_is_written(tmp_path):
    with pytest.raises(fx.OutputError, match=r"unknown extension '.avi'; use one of .png, .gif, .mp4, .webp"):
        writers.check_output(tmp_path / "a.avi")
    with pytest.raises(fx.OutputError, match=r"output folder .* does not exist"):
        writers.check_output(tmp_path / "missing" / "a.gif")
    assert list(tmp_path.iterdir()) == []


def test_mp4_without_the_extra_says_how_to_get_it(tmp_path):
    try:
        import imageio_ffmpeg  # noqa: F401
    except ImportError:
        with pytest.raises(fx.OutputError, match=r"MP4 output needs the mp4 extra: pip install 'fx\[mp4\]'"):
            writers.check_output(tmp_path / "a.mp4")
    else:
        writers.write(tmp_path / "a.mp4", frames_of(4, 32, 16), 25)
        assert (tmp_path / "a.mp4").stat().st_size > 0


def test_an_existing_file_is_replaced_only_by_a_complete_one(tmp_path, monkeypatch):
    path = tmp_path / "a.gif"
    writers.write(path, frames_of(2), 25)
    before = path.read_bytes()

    def broken(*args, **kwargs):
        raise RuntimeError("disk full")

    monkeypatch.setattr(Image.Image, "tobytes", broken)  # what codes the GIF's frames (render.gif)
    with pytest.raises(RuntimeError, match="disk full"):
        writers.write(path, frames_of(4), 25)
    assert path.read_bytes() == before and [f.name for f in tmp_path.iterdir()] == ["a.gif"]


# ------------------------------------------------------------------ golden images


def golden_scene():
    """A deterministic 128x128 scene with every primitive: sparks, a streak, strands, flakes, dust."""
    rng = np.random.default_rng(4)
    sparks = pool(rng.normal(0, 0.8, (300, 3)), vel=rng.normal(0, 3, (300, 3)))
    hair_nodes = 8
    hair = pool(
        np.concatenate(
            [
                np.stack([np.full(hair_nodes, x), -0.2 - 0.2 * np.arange(hair_nodes), 0.1 * np.arange(hair_nodes)], 1)
                for x in (-1.6, -1.3, -1.0)
            ]
        )
    )
    flakes = fx.Particles(capacity=6, columns=["orientation", "color"])
    q = rng.normal(size=(6, 4))
    flakes.add(
        pos=rng.uniform(-1.5, 1.5, (6, 3)) * [1, 1, 0.3] + [0.8, 0.6, 0],
        orientation=q,
        color=rng.uniform(0.2, 1, (6, 3)),
    )
    dust = pool(rng.uniform(-1, 1, (60, 3)) * [1.5, 0.5, 0.5] + [0, -1.2, 0])
    layers = [
        render.Streaks(sparks, color=(1.0, 0.6, 0.25), energy=0.6, radius=0.01),
        render.Strands(
            hair, nodes=hair_nodes, width=0.02, root_color=(0.4, 0.25, 0.1), tip_color=(1, 0.8, 0.5), energy=0.8
        ),
        render.Quads(flakes, extent=(0.3, 0.2), brightness=0.9),
        render.Sprites(dust, color=(0.6, 0.7, 0.9), alpha=0.4, radius=0.06),
    ]
    look = render.Look(
        background_top=(0.0, 0.0, 0.01), background_bottom=(0.02, 0.02, 0.05), bloom=0.5, bloom_threshold=0.5
    )
    return scene_of(sparks, layers, look=look)


def test_golden_frame(image_regression, ndarrays_regression):
    frame = render.Renderer(W, H).render(*golden_scene())
    # the PNG is for eyes (image_regression judges only the mean difference); every pixel must match
    # within 3 of 255 levels: float atomics sum in thread order, so the last bits may differ, never
    # more (pytest --force-regen rewrites both)
    image_regression.check(_png_bytes(frame), diff_threshold=0.5)
    ndarrays_regression.check(
        {"rgb": frame.astype(np.float32)},  # floats: an integer array would be compared exactly, tolerance or not
        basename="test_golden_frame_rgb",
        default_tolerance={"atol": 3, "rtol": 0},
    )


def _png_bytes(frame):
    import io

    buffer = io.BytesIO()
    Image.fromarray(frame).save(buffer, format="PNG")
    return buffer.getvalue()
