"""The fireworks' look: blackbody spark colours, smoke from the bursts in the wind, a city skyline."""

import dataclasses

import numpy as np
import pytest

import effects
import fx
import render
from fx import blackbody, runtime


def test_blackbody_6504_k_is_about_white_and_cooler_is_redder():
    r, g, b = blackbody.rgb(6504.0)
    assert max(r, g, b) / min(r, g, b) < 1.07  # D65 lies a little off the Planckian locus
    ratios = [blackbody.rgb(t)[0] / max(blackbody.rgb(t)[2], 1e-9) for t in (9000, 6500, 4000, 3000, 2000)]
    assert all(a < b for a, b in zip(ratios, ratios[1:]))
    luminance = np.dot(blackbody.rgb(2500.0), blackbody.LUMINANCE)
    assert luminance == pytest.approx(1.0) and max(blackbody.rgb(2500.0, "max")) == pytest.approx(1.0)


@pytest.mark.parametrize("kelvin, x, y", [(1800, 0.5496, 0.4081), (3000, 0.4369, 0.4041), (5500, 0.3323, 0.3411)])
def test_blackbody_chromaticity_matches_the_tabulated_planckian_locus(kelvin, x, y):
    # CIE 1931 2-degree values as in Mitchell Charity's blackbody colour table; the gaussian CMF
    # fit is within a few thousandths of them
    got = blackbody.chromaticity(kelvin)
    assert got == pytest.approx((x, y), abs=0.006)


def test_blackbody_refuses_bad_temperatures_in_one_line():
    with pytest.raises(fx.ParameterError, match=r"temperature=-5"):
        blackbody.rgb(-5)
    with pytest.raises(fx.ParameterError, match=r"normalise='peak' is not allowed"):
        blackbody.rgb(3000, "peak")


def test_spark_temperatures_retune_without_compiling_and_set_the_colour():
    effect = effects.build("fireworks", {"burst.count": 40, "launch.salvos": 6, "burst.patterns": ["peony"]}, seed=1)
    for _ in range(60):
        effect.scene.advance()
    before = runtime.kernels_compiled()
    effect.retune({"spark.hot": 9000.0, "spark.cool": 1200.0})
    for _ in range(80):
        effect.scene.advance()
    assert runtime.kernels_compiled() == before
    state = effect.pool("sparks").state()
    u = state["age"] / state["life"]
    old, young = u > 0.6, u < 0.25
    ratio = state["color"][:, 0] / np.maximum(state["color"][:, 2], 1e-9) * state["tint"][:, 2] / state["tint"][:, 0]
    assert old.any() and young.any() and ratio[old].min() > 3 * ratio[young].max()  # red embers, white-hot sparks


def _smoke_run(wind):
    effect = effects.build(
        "fireworks",
        {
            "launch.count": 1,
            "launch.salvos": 1,
            "burst.count": 20,
            "smoke.puffs": 16,
            "smoke.wind": wind,
            "smoke.life": 8.0,
        },
        seed=2,
    )
    scene, rockets, smoke = effect.scene, effect.pool("rockets"), effect.pool("smoke")
    burst_at = None
    while burst_at is None:
        alive = rockets.state()
        scene.advance()
        if len(alive["pos"]) and not len(rockets.state()["pos"]):
            burst_at = alive["pos"][0]
    return effect, scene, smoke, burst_at


def test_smoke_is_born_where_the_rocket_bursts_and_drifts_with_the_wind():
    effect, scene, smoke, burst_at = _smoke_run(wind=2.0)
    puffs = smoke.state()
    assert len(puffs["pos"]) == effect.params.smoke.puffs
    assert np.linalg.norm(puffs["pos"].mean(axis=0) - burst_at) < 2.0  # a frame's flight from the burst
    for _ in range(90):  # 3 s: the puffs have long picked up the wind (1 / 0.8 s)
        scene.advance()
    first = smoke.state()["pos"].mean(axis=0)
    for _ in range(60):
        scene.advance()
    drift = smoke.state()["pos"].mean(axis=0) - first
    wind = effects.fireworks.smoke_wind(effect.params)
    expected = np.asarray(wind) * 2.0 + np.asarray(effects.fireworks.SMOKE_RISE) / 0.8 * 2.0
    assert np.linalg.norm(drift - expected) < 0.15 * np.linalg.norm(expected)
    sizes = smoke.state()["size"] / smoke.state()["birth_size"]
    assert sizes.min() > 1.0  # they have grown


def test_smoke_is_lit_by_its_burst_then_a_dim_grey():
    effect, scene, smoke, _ = _smoke_run(wind=1.0)
    for _ in range(5):
        scene.advance()
    lit = smoke.state()
    for _ in range(150):
        scene.advance()
    late = smoke.state()
    tint = lit["tint"][0] / lit["tint"][0].max()
    assert np.allclose(lit["color"][0] / lit["color"][0].max(), tint, atol=1e-3)  # its burst's colour
    grey = late["color"].mean(axis=0)
    assert grey.max() < 0.5 * lit["color"].mean(axis=0).max() and grey[2] > grey[0]  # dim and cool


def test_smoke_and_the_skyline_turn_off():
    effect = effects.build("fireworks", {"smoke.puffs": 0, "burst.count": 20}, seed=1)
    assert not any(isinstance(layer, render.Sprites) for layer in effect.view.layers)
    for _ in range(60):
        effect.scene.advance()
    assert effect.emitter("smoke").spawned == 0


def _skyline_frame(size=(64, 48), **options):
    scene = effects.build("fireworks", {"burst.count": 1, "launch.salvos": 1}, seed=0).scene
    camera = render.Camera(eye=(0.0, 15.0, 46.0), target=(0.0, 26.0, 0.0), fov=58.0)
    look = render.Look(background_top=(0.1, 0.1, 0.1), background_bottom=(0.1, 0.1, 0.1), bloom=0.0)
    renderer = render.Renderer(*size)
    return renderer, scene, camera, look, render.Skyline(**options)


def test_the_skyline_is_its_colour_below_the_silhouette_and_the_sky_above():
    options = dict(distance=60.0, height=20.0, width=1000.0, windows=0.0, haze=(0.0, 0.0, 0.0), rows=1)
    renderer, scene, camera, look, skyline = _skyline_frame(color=(1.0, 0.0, 0.0), **options)
    # one cell 1000 m wide: one building, centred somewhere in it; find its height from the hash
    image = renderer.render(scene, render.View([skyline], camera, look))
    sky = renderer.render(scene, render.View([], camera, look))
    red = (image[..., 0] > 200) & (image[..., 1] < 30)
    column = red[:, image.shape[1] // 2]
    assert column.any() and not column.all()
    roof = np.nonzero(column)[0].min()  # image rows run top down
    assert column[roof:].all()  # solid below the roof line
    highest = np.nonzero(red.any(axis=1))[0].min()
    np.testing.assert_array_equal(image[:highest], sky[:highest])  # the sky above it, untouched


def test_the_skyline_roof_line_is_where_its_building_height_puts_it():
    renderer, scene, camera, look, skyline = _skyline_frame(
        size=(96, 96), distance=100.0, height=20.0, width=12.0, windows=0.0, haze=(0.0, 0.0, 0.0), rows=1
    )
    image = renderer.render(scene, render.View([skyline], camera, look))
    dark = image[..., 0] < image[0, 0, 0] - 10  # darker than the sky: the building (or the ground)
    roof_row = np.nonzero(dark.any(axis=1))[0].min()  # the highest roof (image rows run top down)
    assert roof_row < 96 - camera.project([[0.0, 3.0, -100.0]], 96, 96)[1][0]  # a building, not the ground
    # the building's top: the pixel row where the camera sees y = top on the plane z = -100
    tops = [20.0 * (0.35 + 1.3 * (k / 256) ** 2) * mast for k in range(256) for mast in (1.0, 1.12)]  # or its mast
    rows = [96 - camera.project([[0.0, top, -100.0]], 96, 96)[1][0] for top in tops]
    assert min(abs(roof_row - r) for r in rows) <= 1.0


def test_the_skyline_retunes_without_compiling():
    renderer, scene, camera, look, skyline = _skyline_frame()
    renderer.render(scene, render.View([skyline], camera, look))
    before = runtime.kernels_compiled()
    for change in ({"height": 40.0}, {"distance": 500.0, "rows": 3}, {"windows": 0.5, "seed": 4}):
        renderer.render(scene, render.View([dataclasses.replace(skyline, **change)], camera, look))
    assert runtime.kernels_compiled() == before


@pytest.mark.parametrize(
    "options, message",
    [
        ({"distance": 0.0}, r"distance=0.0"),
        ({"rows": 9}, r"rows=9"),
        ({"axis": (0.0, 1.0, 0.0)}, r"axis=\(0.0, 1.0, 0.0\) is not allowed; use a horizontal direction"),
        ({"color": (1.0, -1.0, 0.0)}, r"color=\(1.0, -1.0, 0.0\) is not allowed; use linear RGB"),
        ({"windows": 1.5}, r"windows=1.5"),
        ({"haze_height": 0.0}, r"haze_height=0.0"),
        ({"width": "wide"}, r"width='wide' is not a number"),
    ],
)
def test_the_skyline_refuses_bad_input_in_one_line(options, message):
    with pytest.raises(fx.ParameterError, match=message):
        render.Skyline(**options)
