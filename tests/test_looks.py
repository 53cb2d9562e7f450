"""The look layers and lens: a traced floor (its shading, depth, shadows and wet reflections), a light
shaft against a numerical integral of its scattering, depth of field, soft particles, the quads'
two sides and sheen, each checked against what its docstring's formula gives."""

import math

import numpy as np
import pytest

import fx
import render
from fx.errors import ParameterError
from render import floor_trace
from render.raster import FAR
from render.shaft import BLOCK, NO_ALBEDO, NO_TRACE, ShaftBuffers, scatter_and_compose

W, H = 96, 64
BLACK = render.Look(tonemap="clamp", dither=False)
CAMERA = render.Camera(eye=(0.0, 1.5, 6.0), target=(0.0, 0.5, 0.0), fov=60.0)


def pool(pos, vel=None, columns=()):
    pos = np.atleast_2d(np.asarray(pos, dtype=float))
    p = fx.Particles(capacity=len(pos), columns=columns)
    p.add(pos=pos, vel=np.zeros_like(pos) if vel is None else vel)
    return p


def draw(layers, pool_=None, camera=CAMERA, look=BLACK, size=(W, H)):
    """The renderer after drawing the layers (its raster holds the HDR frame and the depth)."""
    pool_ = pool_ if pool_ is not None else pool([(50.0, 50.0, 50.0)])
    sim = fx.Simulation(pool_, forces=[], dt=1 / 30)
    renderer = render.Renderer(*size)
    renderer.render(fx.Scene([sim], fps=30), render.View(layers, camera, look))
    return renderer


def rays(camera, size, offset=0.5):
    """Unit ray directions (W, H, 3) through pixel positions (i + offset, j + offset), from the
    camera's basis (float64)."""
    right, up, forward = camera.basis()
    f = camera.focal(size[1])
    i, j = np.meshgrid(np.arange(size[0]) + offset, np.arange(size[1]) + offset, indexing="ij")
    d = forward + ((i - size[0] / 2) / f)[..., None] * right + ((j - size[1] / 2) / f)[..., None] * up
    return d / np.linalg.norm(d, axis=-1, keepdims=True)


def test_a_plain_floor_is_lit_by_its_formula_and_records_the_depth_of_the_plane():
    floor = render.Floor(height=0.2, color=(0.5, 0.4, 0.3), light=(0.0, 1.0, 0.0), key=0.8, ambient=0.3)
    renderer = draw([floor])
    d = rays(CAMERA, (W, H))
    t = (0.2 - CAMERA.eye[1]) / d[..., 1]
    on = (d[..., 1] < 0) & (t * (d @ CAMERA.basis()[2]) >= CAMERA.near)
    assert on.mean() > 0.3 and not on.all()  # the frame shows floor and sky
    depth = renderer.raster.depth.to_numpy()
    np.testing.assert_allclose(depth[on], (t * (d @ CAMERA.basis()[2]))[on], rtol=1e-4)
    assert np.all(depth[~on] == np.float32(FAR))
    expected = 0.8 * np.array([0.5, 0.4, 0.3]) * (0.3 + 0.7 * 1.0)  # key x albedo x (ambient + (1 - ambient) l_y)
    np.testing.assert_allclose(renderer.raster.hdr.to_numpy()[on], np.broadcast_to(expected, (on.sum(), 3)), rtol=1e-5)


def test_points_under_the_floor_are_hidden_and_points_above_it_are_not():
    floor = render.Floor(color=(0.0, 0.0, 0.0), ambient=0.0, key=0.0)
    for y, seen in ((-0.3, False), (0.3, True)):
        sparks = pool([(0.0, y, 0.0)])
        renderer = draw([floor, render.Points(sparks, energy=1.0, radius=0.01)], sparks)
        assert (renderer.raster.hdr.to_numpy().sum() > 0.01) == seen  # energy 1 x (64 / 512)^2 x 3 channels


def test_a_shadow_blob_darkens_the_floor_under_a_caster_by_exp_of_its_optical_depth():
    light = (0.0, 1.0, 0.0)
    floor_of = lambda casters: render.Floor(  # noqa: E731
        color=(1.0, 1.0, 1.0), light=light, key=1.0, ambient=0.0, shadow_pool=casters, shadow_radius=0.5,
        shadow=0.7, softness=0.0,
    )  # fmt: skip
    caster = pool([(0.0, 1.0, 0.0)])
    lit = draw([floor_of(None)], caster).raster.hdr.to_numpy()[..., 0]
    shaded = draw([floor_of(caster)], caster).raster.hdr.to_numpy()[..., 0]
    _, py, *_ = CAMERA.project([(0.0, 0.0, 0.0)], W, H)  # the blob's centre, straight under the caster
    i, j = W // 2, int(py[0])
    # no penumbra (softness 0): the centre's optical depth is `shadow` (less a little: the pixel centre is
    # up to half a pixel off the blob's, whose sigma is 2.3 px across and 0.9 px up the screen)
    assert shaded[i, j] / lit[i, j] == pytest.approx(math.exp(-0.7), rel=0.06)
    far = shaded[2, 2] / lit[2, 2]
    assert far == pytest.approx(1.0, abs=1e-6)


def test_a_wet_floor_reflects_a_point_where_its_mirror_image_projects():
    spark = pool([(0.5, 0.8, 0.0)])
    dry = render.Floor(color=(0.0, 0.0, 0.0), ambient=0.0, key=0.0)
    wet = render.Floor(color=(0.0, 0.0, 0.0), ambient=0.0, key=0.0, wet=1.0, reflections=True)
    layers = [render.Points(spark, energy=1.0, radius=0.01)]
    difference = (
        draw([wet, *layers], spark).raster.hdr.to_numpy() - draw([dry, *layers], spark).raster.hdr.to_numpy()
    ).sum(axis=2)
    # the sky term adds nothing on a black background; what is left is the reflection
    px, py, *_ = CAMERA.project([(0.5, -0.8, 0.0)], W, H)
    peak = np.unravel_index(np.argmax(difference), difference.shape)
    # drawn at a quarter of the frame's sides: the peak is the nearest pixel to a texel centre
    assert abs(peak[0] + 0.5 - px[0]) <= 2.5 and abs(peak[1] + 0.5 - py[0]) <= 2.5
    d = np.subtract((0.5, -0.8, 0.0), CAMERA.eye)
    cos = abs(d[1]) / np.linalg.norm(d)
    reflectance = 0.02 + 0.98 * (1 - cos) ** 5
    energy = (H / 512) ** 2  # a point's energy 1, in a frame H pixels high
    assert difference.sum() / 3 == pytest.approx(energy * reflectance, rel=0.05)  # times R, in white


def test_a_reflected_pass_skips_particles_below_the_plane():
    sunk = pool([(0.0, -0.5, 0.0)])
    wet = render.Floor(color=(0.0, 0.0, 0.0), ambient=0.0, key=0.0, wet=1.0, reflections=True)
    renderer = draw([wet, render.Points(sunk, energy=1.0, radius=0.01)], sunk)
    assert renderer.raster.hdr.to_numpy().sum() == 0.0


def test_the_shafts_closed_form_matches_a_numerical_integral_along_the_ray():
    camera = render.Camera(eye=(0.0, 1.5, 6.0), target=(0.0, 1.5, 0.0), fov=60.0)
    shaft = render.LightShaft((-2.0, 4.0, -1.0), (1.0, 0.0, 0.5), width=0.4, density=0.5, anisotropy=0.4, pool=0.0)
    raster = render.Renderer(W, H).raster
    buffers = ShaftBuffers(W, H)  # the scattering at the centres of BLOCK x BLOCK pixel blocks
    values = shaft.values()
    scatter_and_compose(raster.hdr, buffers, NO_ALBEDO, NO_TRACE, raster.depth, camera.packed(W, H), values, 0, False)
    got = buffers.half.to_numpy()[..., 0]
    start, axis = np.array(shaft.start), values[3:6].astype(float)
    length, w, g = float(values[6]), 0.4, 0.4
    d = rays(camera, (W, H), offset=BLOCK / 2)[::BLOCK, ::BLOCK]  # the block centres: BLOCK (i + 1/2)
    t = np.linspace(0.0, 100.0, 200001)[:, None, None]
    checked = 0
    for i, j in [(5, 4), (10, 8), (12, 6), (15, 10), (3, 12), (8, 5)]:
        r = np.array(camera.eye) + t[:, 0, 0, None] * d[i, j]
        s = (r - start) @ axis
        off = (r - start) - s[:, None] * axis
        inside = (s >= 0) & (s <= length)
        integral = np.trapezoid(np.exp(-(off**2).sum(1) / (2 * w * w)) * inside, t[:, 0, 0])
        cos = -d[i, j] @ axis
        phase = (1 - g * g) / (4 * math.pi * (1 + g * g - 2 * g * cos) ** 1.5)
        expected = 1.0 * 0.5 * phase * integral
        if expected > 1e-4:
            checked += 1
            assert got[i, j] == pytest.approx(expected, rel=2e-3)
    assert checked >= 2


def test_depth_of_field_keeps_a_points_energy_and_widens_it_by_the_circle_of_confusion():
    sharp_camera = render.Camera(eye=(0.0, 0.0, 5.0), target=(0.0, 0.0, 0.0), fov=60.0)
    lens = render.Camera(eye=(0.0, 0.0, 5.0), target=(0.0, 0.0, 0.0), fov=60.0, aperture=1.0, focus=10.0)
    spark = pool([(0.0, 0.0, 0.0)])
    layer = [render.Points(spark, energy=1.0, radius=0.002)]
    sharp = draw(layer, spark, sharp_camera).raster.hdr.to_numpy()[..., 0]
    blurred = draw(layer, spark, lens).raster.hdr.to_numpy()[..., 0]
    assert blurred.sum() == pytest.approx(sharp.sum(), rel=1e-4)  # energy kept
    i, j = np.meshgrid(np.arange(W) + 0.5, np.arange(H) + 0.5, indexing="ij")
    spread = math.sqrt((blurred * ((i - W / 2) ** 2)).sum() / blurred.sum())  # the gaussian's sigma in x, px
    coc = 0.5 * lens.focal(H) * abs(1 / 10.0 - 1 / 5.0)  # (aperture / 2) f |1/focus - 1/z|: 2.8 px
    assert spread == pytest.approx(coc / 2, rel=0.1)  # sigma = half the widened radius
    in_focus = render.Camera(eye=(0.0, 0.0, 5.0), target=(0.0, 0.0, 0.0), fov=60.0, aperture=0.1, focus=5.0)
    np.testing.assert_array_equal(draw(layer, spark, in_focus).raster.hdr.to_numpy()[..., 0], sharp)


def test_a_soft_sprite_fades_linearly_with_its_gap_to_the_floor():
    camera = render.Camera(eye=(0.0, 3.0, 0.01), target=(0.0, 0.0, 0.0), fov=60.0)  # looking down at the floor
    floor = render.Floor(color=(0.0, 0.0, 0.0), ambient=0.0, key=0.0)
    opacity = {}
    for label, under, soft in (("free", [], 0.0), ("half", [floor], 0.2), ("hard", [floor], 0.0)):
        mote = pool([(0.0, 0.1, 0.0)])
        layers = [*under, render.Sprites(mote, color=(1.0, 1.0, 1.0), alpha=0.5, radius=0.05, soft=soft)]
        renderer = draw(layers, mote, camera)
        opacity[label] = renderer.raster.hdr.to_numpy()[W // 2, H // 2, 0]  # over black: the sprite's alpha
    assert opacity["free"] > 0.1
    assert opacity["hard"] == opacity["free"]  # 0.1 m above the floor: in front of it, uncut
    assert opacity["half"] == pytest.approx(opacity["free"] / 2, rel=0.03)  # gap 0.1 m of soft 0.2 m


def test_a_quad_shows_its_back_dimmer_and_glints_at_the_mirror_angle():
    camera = render.Camera(eye=(0.0, 0.0, 3.0), target=(0.0, 0.0, 0.0), fov=40.0)
    flakes = fx.Particles(capacity=1, columns=["orientation", "color"])
    shade = {}
    for label, q in (("face", (1.0, 0.0, 0.0, 0.0)), ("back", (0.0, 1.0, 0.0, 0.0))):  # w x y z: a half turn
        flakes = fx.Particles(capacity=1, columns=["orientation", "color"])
        flakes.add(pos=[(0.0, 0.0, 0.0)], orientation=[q], color=[(0.5, 0.5, 0.5)])
        quad = render.Quads(flakes, extent=(0.5, 0.5), light=(0.0, 0.0, 1.0), ambient=0.2, back=0.6, sheen=0.0)
        shade[label] = draw([quad], flakes, camera).raster.hdr.to_numpy()[W // 2, H // 2, 0]
    assert shade["face"] == pytest.approx(0.5, rel=1e-5)  # lit face-on: colour x (ambient + (1 - ambient) 1)
    assert shade["back"] == pytest.approx(0.6 * 0.5, rel=1e-5)
    glinting = render.Quads(flakes, extent=(0.5, 0.5), light=(0.0, 0.0, 1.0), ambient=0.2, back=0.6, sheen=0.4)
    assert draw([glinting], flakes, camera).raster.hdr.to_numpy()[W // 2, H // 2, 0] == pytest.approx(
        0.6 * 0.5 + 0.4, rel=1e-3
    )  # the half vector is the normal there: the full sheen


def test_a_lamp_lights_the_floor_under_it_by_the_inverse_square_and_shows_as_a_glow():
    lamp = (0.0, 2.0, 0.0)
    floor = render.Floor(
        color=(0.5, 0.5, 0.5), key=0.0, ambient=0.0, lamps=(lamp,), lamp_color=(1, 1, 1), lamp_power=3.0
    )
    renderer = draw([floor])
    px, py, *_ = CAMERA.project([(0.0, 0.0, 0.0)], W, H)
    i, j = int(px[0]), int(py[0])
    d = rays(CAMERA, (W, H))[i, j]
    spot = np.array(CAMERA.eye) + d * (-CAMERA.eye[1] / d[1])  # the floor point the pixel sees
    q = np.subtract(lamp, spot)
    expected = 0.5 * 3.0 * (q[1] / np.linalg.norm(q)) / (q @ q)  # albedo x power max(l_y, 0) / d^2
    assert renderer.raster.hdr.to_numpy()[i, j, 0] == pytest.approx(expected, rel=1e-4)
    lit = draw([floor, render.Lamps((lamp,), color=(1, 1, 1), energy=1.0, radius=0.01)]).raster.hdr.to_numpy()
    glow = lit.sum() - renderer.raster.hdr.to_numpy().sum()
    assert glow == pytest.approx(3 * (H / 512) ** 2, rel=1e-3)  # the lamp's energy, in white


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: render.Floor(light=(0.0, -1.0, 0.0)), "must come from above"),
        (lambda: render.Floor(pattern="marble"), "pattern='marble'"),
        (lambda: render.Floor(wet=1.5), "wet=1.5"),
        (lambda: render.Floor(shadow_pool="flakes"), "shadow_pool='flakes'"),
        (lambda: render.LightShaft((0, 1, 0), (0, 1, 0)), "coincide"),
        (lambda: render.LightShaft((0, 1, 0), (0, 0, 0), anisotropy=1.0), "anisotropy=1.0"),
        (lambda: render.Camera(aperture=-0.1), "aperture=-0.1"),
        (lambda: render.Camera(focus=0.0), "focus=0.0"),
        (lambda: render.Sprites(pool([(0, 0, 0)]), soft=-1.0), "soft=-1.0"),
        (lambda: render.Quads(pool([(0, 0, 0)], columns=["orientation", "color"]), back=2.0), "back=2.0"),
        (lambda: render.View([render.Floor()], render.Camera(kind="orthographic")), "use a perspective camera"),
        (lambda: render.Camera(kind="orthographic", aperture=0.5), "needs a perspective camera"),
        (lambda: render.Floor(color=(-0.1, 0.2, 0.2)), "each >= 0"),
        (lambda: render.LightShaft((0, 1, 0), (0, 0, 0), color=(1, -1, 1)), "each >= 0"),
        (lambda: render.Floor(lamps=[(0, 1, 0)] * 17), "at most 16"),
        (lambda: render.Floor(lamps="north"), "lamps='north'"),
        (lambda: render.Lamps(((0, 1, 0),), energy=-1.0), "energy=-1.0"),
        (lambda: render.Lamps(((0, float("nan"), 0),)), "finite"),
    ],
)
def test_bad_look_parameters_are_refused_in_one_line(make, message):
    with pytest.raises(ParameterError, match=message.replace("(", r"\(").replace(")", r"\)")):
        make()


def test_depth_of_field_blurs_the_opaque_floor_away_from_focus_and_keeps_it_sharp_at_focus():
    floor = render.Floor(color=(0.5, 0.5, 0.5), pattern="tiles", spacing=0.3, contrast=0.8, ambient=1.0, key=1.0)
    pinhole = draw([floor])
    _, py, z, *_ = CAMERA.project([(0.0, 0.0, -2.0)], W, H)  # focus on the floor 2 m behind the origin
    lens = render.Camera(
        eye=CAMERA.eye, target=CAMERA.target, fov=CAMERA.fov, aperture=0.4, focus=float(z[0]), blur_surfaces=True
    )  # fmt: skip
    blurred = draw([floor], camera=lens)
    sharp_hdr, soft_hdr = pinhole.raster.hdr.to_numpy()[..., 0], blurred.raster.hdr.to_numpy()[..., 0]
    depth = pinhole.raster.depth.to_numpy()
    coc = 0.2 * lens.focal(H) * np.abs(1 / z[0] - 1 / np.where(depth < FAR, depth, np.inf))
    in_focus, defocused = (depth < FAR) & (coc < 1.0), (depth < FAR) & (coc > 2.0)
    assert in_focus.sum() > 20 and defocused.sum() > 200
    np.testing.assert_array_equal(soft_hdr[in_focus], sharp_hdr[in_focus])  # a blur within a pixel: untouched
    assert soft_hdr[defocused].std() < 0.8 * sharp_hdr[defocused].std()  # the tiles' contrast blurred away
    assert soft_hdr[defocused].mean() == pytest.approx(sharp_hdr[defocused].mean(), rel=0.05)  # light kept


def test_a_shared_renderer_draws_a_shaft_over_the_sky_as_a_fresh_one_does():
    # a floor seen from above leaves its albedo in the renderer's trace; a level view must not read it
    above = render.Camera(eye=(0.0, 6.0, 0.5), target=(0.0, 0.0, 0.0), fov=60.0)
    level = render.Camera(eye=(0.0, 0.3, 6.0), target=(0.0, 0.3, -10.0), fov=60.0)
    floor = render.Floor(color=(0.9, 0.9, 0.9))
    shaft = render.LightShaft((0.0, 3.0, -30.0), (0.0, 0.0, -60.0), width=2.0, density=0.3, pool=5.0)
    spark = pool([(50.0, 50.0, 50.0)])
    sim = fx.Simulation(spark, forces=[], dt=1 / 30)
    scene = fx.Scene([sim], fps=30)
    shared = render.Renderer(W, H)
    shared.render(scene, render.View([floor], above, BLACK))
    view = render.View([shaft], level, BLACK)  # no floor in this view
    np.testing.assert_array_equal(shared.render(scene, view), render.Renderer(W, H).render(scene, view))


def kernels_a_retune_compiles(name, built_with, change):
    """How many kernels re-tuning the effect (built with built_with, one frame drawn) by change and
    drawing a frame compiles."""
    import effects
    from fx import runtime

    effect = effects.build(name, built_with)
    renderer = render.renderer_for(48, 32)
    effect.scene.advance()
    renderer.render(effect.scene, effect.view)
    before = runtime.kernels_compiled()
    effect.retune(change)
    effect.scene.advance()
    renderer.render(effect.scene, effect.view)
    return runtime.kernels_compiled() - before


def test_an_aperture_retuned_from_zero_with_blurred_surfaces_compiles_nothing():
    built_with = {"lens.floor": "blurred", "lens.aperture": 0.0, "motes.count": 50}
    assert kernels_a_retune_compiles("dust", built_with, {"lens.aperture": 0.1}) == 0


def test_street_lamps_retuned_from_none_compile_nothing():
    assert kernels_a_retune_compiles("rain", {"look.lamps": 0, "drops.rate": 100.0}, {"look.lamps": 3}) == 0


def test_a_camera_paths_focus_moves_smoothly_between_keys():
    a = render.Camera(eye=(0.0, 0.0, 5.0), target=(0.0, 0.0, 0.0), aperture=0.1)  # in focus at the target: 5 m
    b = render.Camera(eye=(0.0, 0.0, 5.0), target=(0.0, 0.0, 0.0), aperture=0.1, focus=10.0)
    path = render.CameraPath([(0.0, a), (1.0, b)])
    focus = [path.at(t).focus_distance() for t in (0.0, 0.5, 0.999, 1.0)]
    assert focus[0] == 5.0 and focus[1] == pytest.approx(7.5) and focus[2] == pytest.approx(10.0, abs=0.01)
    assert focus[3] == 10.0
    with pytest.raises(ParameterError, match="blur_surfaces"):
        render.CameraPath([(0.0, a), (1.0, render.Camera(blur_surfaces=True))])


@pytest.mark.parametrize("size", [(64, 48), (50, 30), (321, 181)])
def test_a_reflection_lands_where_its_mirror_image_projects_at_any_frame_size(size):
    w, h = size
    spark = pool([(0.5, 0.8, 0.0)])
    dry = render.Floor(color=(0.0, 0.0, 0.0), ambient=0.0, key=0.0)
    wet = render.Floor(color=(0.0, 0.0, 0.0), ambient=0.0, key=0.0, wet=1.0, reflections=True)
    layers = [render.Points(spark, energy=1.0, radius=0.01)]
    shown = draw([wet, *layers], spark, size=size)
    reflectance = shown.raster.extras["floor"].traced[floor_trace.REFLECTANCE]  # its planes, [i, j]
    seen = (shown.raster.hdr.to_numpy() - draw([dry, *layers], spark, size=size).raster.hdr.to_numpy()).sum(axis=2)
    reflection = np.where(reflectance > 0, seen / np.maximum(reflectance, 1e-9), 0.0)  # the buffer's light, before R
    px, py, *_ = CAMERA.project([(0.5, -0.8, 0.0)], w, h)
    i, j = np.meshgrid(np.arange(w) + 0.5, np.arange(h) + 0.5, indexing="ij")
    centre = (reflection * i).sum() / reflection.sum(), (reflection * j).sum() / reflection.sum()
    assert abs(centre[0] - px[0]) < 0.6 and abs(centre[1] - py[0]) < 0.6  # its light's centre, not its texel


def test_a_light_shaft_behind_an_opaque_quad_does_not_show_through_it_without_a_floor():
    camera = render.Camera(eye=(0.0, 0.0, 3.0), target=(0.0, 0.0, 0.0), fov=40.0)
    flakes = fx.Particles(capacity=1, columns=["orientation", "color"])
    flakes.add(pos=[(0.0, 0.0, 0.0)], orientation=[(1.0, 0.0, 0.0, 0.0)], color=[(0.0, 0.0, 0.0)])
    quad = render.Quads(flakes, extent=(1.5, 1.5), light=(0.0, 0.0, 1.0), ambient=0.0, back=0.6, sheen=0.0)
    shaft = render.LightShaft((-3.0, 0.0, -2.0), (3.0, 0.0, -2.0), width=0.3, density=0.5, pool=0.0)  # behind it
    scene = fx.Scene([fx.Simulation(flakes, forces=[], dt=1 / 30)], fps=30)
    renderer = render.Renderer(96, 64)
    renderer.render(scene, render.View([quad, shaft], camera, render.Look(tonemap="clamp", dither=False)))
    hdr = renderer.raster.hdr.to_numpy()
    assert hdr[48, 32].max() == 0.0  # the black quad, unlit by the beam behind it
    assert hdr[2, 32].max() > 1e-3  # beside the quad the beam shows
