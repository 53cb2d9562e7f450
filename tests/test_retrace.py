"""A moving camera traces the floor and the skyline again every frame, with kernels (render.floor_retrace,
render.skyline_retrace); a still one, in NumPy (render.floor_trace, render.skyline.trace). The two give the
same planes to float rounding, and the kernels take over only once the camera has moved at two traces in a
row."""

import numpy as np
import pytest

import fx
import render
from render import floor_retrace, floor_trace, skyline, skyline_retrace

W, H = 160, 120
BACKGROUND = np.array([0.01, 0.012, 0.02, 0.05, 0.06, 0.09], np.float32)
CAMERA = render.Camera(eye=(0.3, 1.7, 6.0), target=(0.0, 0.6, 0.0), fov=55.0)
FLOORS = {
    "plain, fogged": render.Floor(color=(0.4, 0.35, 0.3), fade=20.0),
    "grid": render.Floor(pattern="grid", spacing=0.5, line=0.03, contrast=0.6),
    "tiles, grain": render.Floor(pattern="tiles", spacing=0.8, grain=0.4),
    "boards, wet puddles, lamps": render.Floor(
        pattern="boards", grain=0.3, wet=0.9, puddles=0.5, lamps=((1.0, 3.0, -2.0), (-2.0, 2.5, -6.0)), fade=40.0
    ),
}


@pytest.mark.parametrize("name", sorted(FLOORS))
def test_the_floors_kernel_trace_gives_numpys_planes_to_float_rounding(name):
    values, cam = FLOORS[name].values(), CAMERA.packed(W, H)
    traced, albedo = floor_trace.trace(cam, values, BACKGROUND, W, H)
    again, again_albedo = np.full_like(traced, 7.0), np.full_like(albedo, 7.0)
    floor_retrace.retrace(cam, values, BACKGROUND, again, again_albedo)
    on = traced[floor_trace.DEPTH] < 1e29
    assert 0.3 * W * H < on.sum() < W * H  # the floor fills the lower part of the frame
    np.testing.assert_array_equal(again[floor_trace.DEPTH] < 1e29, on)
    np.testing.assert_allclose(again[:, on], traced[:, on], rtol=1e-5, atol=1e-9)
    np.testing.assert_allclose(again_albedo[:, on], albedo[:, on], rtol=1e-5, atol=1e-9)


def test_the_skylines_kernel_trace_gives_numpys_change_to_float_rounding():
    city = render.Skyline(distance=60.0, height=12.0, width=6.0, rows=3, windows=0.4, seed=5)
    cam = CAMERA.packed(W, H)
    change = skyline.trace(city, cam, BACKGROUND, W, H)
    again = np.full_like(change, 7.0)  # every row traced: the rows the city cannot reach come back zero
    skyline_retrace.retrace(again, BACKGROUND, cam, city.values(), city.seed, 0, H)
    assert np.abs(change).max() > 1e-3  # it draws something
    np.testing.assert_allclose(again, change, rtol=0, atol=1e-6)


def test_a_camera_path_traces_with_the_kernels_after_its_first_frame_and_keeps_them_right(monkeypatch):
    flakes = fx.Particles(capacity=1, columns=["color"])
    flakes.add(pos=[(0.0, 1.0, 0.0)], color=[(1.0, 1.0, 1.0)])
    scene = fx.Scene([fx.Simulation(flakes, forces=[], dt=1 / 30)], fps=30)
    floor = FLOORS["boards, wet puddles, lamps"]
    city = render.Skyline(distance=60.0, height=12.0, width=6.0, rows=2, seed=2)
    path = render.CameraPath([(0.0, CAMERA), (0.2, render.Camera(eye=(2.0, 2.5, 5.0), target=(0.0, 0.5, 0.0)))])
    assert path.moves and not CAMERA.moves
    calls = []
    for module in (floor_retrace, skyline_retrace):
        kernel = module.retrace
        monkeypatch.setattr(module, "retrace", lambda *a, k=kernel, m=module: (calls.append(m.__name__), k(*a)))
    renderer = render.Renderer(W, H)
    view = render.View([city, floor, render.Points(flakes, energy=1.0)], path, render.Look())
    for _ in range(4):
        renderer.render(scene, view)
        scene.advance()
    assert calls == ["render.skyline_retrace", "render.floor_retrace"] * 3  # NumPy for the first frame only
    cam = path.at(3 / 30).packed(W, H)
    traced, _ = floor_trace.trace(cam, floor.values(), renderer.raster.background, W, H)
    kept = renderer.raster.extras["floor"].traced
    on = traced[floor_trace.DEPTH] < 1e29
    np.testing.assert_allclose(kept[:, on], traced[:, on], rtol=1e-5, atol=1e-9)
    change = skyline.trace(city, cam, renderer.raster.background, W, H)
    np.testing.assert_allclose(renderer.raster.extras["skyline"][1], change, rtol=0, atol=1e-6)
    # a still camera: NumPy, however often it changes
    still = render.Renderer(W, H)
    for eye_x in (0.0, 0.5, 1.0):
        camera = render.Camera(eye=(eye_x, 1.7, 6.0), target=(0.0, 0.6, 0.0), fov=55.0)
        still.render(scene, render.View([city, floor], camera, render.Look()))
    assert len(calls) == 6
