"""Render benchmarks: `python -m fx.bench render`.

Splat throughput for 1,000,000 particles into 512x512 (nearest pixel, bilinear, gaussian) against
NumPy np.bincount splatting of the same points (projection included, and with the pixel index
precomputed), streaks/s, strand segments/s, and a full frame (100,000 particles, bloom, tone map,
to numpy). Medians of `repeats` runs after a compiling warm-up, ti.sync() before each clock read.
"""

import statistics

import numpy as np
import taichi as ti

import fx
import render

SIZE = 512
CAMERA = render.Camera(eye=(0, 0, 5), target=(0, 0, 0), fov=60)


def _timed(fn, repeats: int, sync: bool = True) -> float:
    from fx.bench.speed import timed

    return statistics.median(timed(fn, repeats, sync))


def _pool(n, seed=0, speed=0.0):
    rng = np.random.default_rng(seed)
    p = fx.Particles(capacity=n)
    p.add(pos=rng.uniform(-2.8, 2.8, (n, 3)) * [1, 1, 0.05], vel=rng.normal(0, speed, (n, 3)) if speed else (0, 0, 0))
    return p


def run(repeats: int = 7) -> list[str]:
    n = 1_000_000
    renderer = render.Renderer(SIZE, SIZE)
    raster = renderer.raster
    cam = CAMERA.packed(SIZE, SIZE)
    p = _pool(n)
    white = np.ones(3, np.float32)
    focal = CAMERA.focal(SIZE) / 5.0  # px per m at the particles' depth

    def splat(radius_px, nearest=False):
        return lambda: raster.points(p, cam, white, 1.0, radius_px / focal, 0.0, False, False, False, nearest, 0.0)

    rows = [
        ("points, nearest pixel", n, _timed(splat(0.5, nearest=True), repeats)),
        ("points, bilinear (r < 1 px)", n, _timed(splat(0.5), repeats)),
        ("points, gaussian (r = 1.5 px)", n, _timed(splat(1.5), repeats)),
    ]

    # NumPy: the same projection and a nearest-pixel splat by bincount, one channel per call
    pos = p.state()["pos"].astype(np.float64)
    right, up, forward = CAMERA.basis()

    def numpy_splat(flat=None):
        if flat is None:
            d = pos - np.asarray(CAMERA.eye)
            z = d @ forward
            f = CAMERA.focal(SIZE) / z
            i = (SIZE / 2 + f * (d @ right)).astype(np.int64)
            j = (SIZE / 2 + f * (d @ up)).astype(np.int64)
            keep = (i >= 0) & (i < SIZE) & (j >= 0) & (j < SIZE)
            flat = (i * SIZE + j)[keep]
        ones = np.ones(flat.size, np.float32)
        return np.stack([np.bincount(flat, ones, SIZE * SIZE) for _ in range(3)], -1)

    d = pos - np.asarray(CAMERA.eye)
    f = CAMERA.focal(SIZE) / (d @ forward)
    i = (SIZE / 2 + f * (d @ right)).astype(np.int64)
    j = (SIZE / 2 + f * (d @ up)).astype(np.int64)
    flat = (i * SIZE + j)[(i >= 0) & (i < SIZE) & (j >= 0) & (j < SIZE)]
    rows += [
        ("numpy bincount x3, projection included", n, _timed(numpy_splat, repeats, sync=False)),
        ("numpy bincount x3, index precomputed", n, _timed(lambda: numpy_splat(flat), repeats, sync=False)),
    ]

    streaks = _pool(100_000, seed=1, speed=6.0)  # ~10 m/s: ~15 px over half a 30 fps frame
    rows.append(("streaks (~15 px long)", 100_000, _timed(
        lambda: raster.points(streaks, cam, white, 1.0, 0.5 / focal, 0.5 / 30, False, False, True, False, 0.0), repeats)))

    strands, nodes = 2000, 32
    rng = np.random.default_rng(2)
    roots = rng.uniform(-2.5, 2.5, (strands, 3)) * [1, 1, 0.05]
    hair = fx.Particles(capacity=strands * nodes)
    hair.add(pos=(roots[:, None, :] + np.arange(nodes)[None, :, None] * [0.004, -0.02, 0]).reshape(-1, 3))
    colour = np.ones(3, np.float32)
    rows.append(("strand segments (8 px x 1 px)", strands * (nodes - 1), _timed(
        lambda: raster.strands(hair, cam, colour, colour, 1.0, 0.002, nodes, strands), repeats)))

    frame_pool = _pool(100_000, seed=3)
    sim = fx.Simulation(frame_pool, forces=[], dt=1 / 30)
    look = render.Look(background=((0.01, 0.01, 0.02), (0, 0, 0)), bloom=0.5, bloom_threshold=0.5)
    scene = render.Scene([sim], [render.Layer(frame_pool, "points", energy=0.5, size=0.004)], CAMERA, look)
    frame_ms = _timed(lambda: renderer.render(scene), repeats) * 1e3

    runtime = fx.runtime.current()
    lines = [f"render benchmark: {SIZE}x{SIZE}, backend {runtime.backend}, taichi {'.'.join(map(str, ti.__version__))}, "
             f"median of {repeats}", "", f"{'case':<40} {'count':>9} {'ms':>8} {'per second':>12}"]
    for name, count, seconds in rows:
        lines.append(f"{name:<40} {count:>9,} {seconds * 1e3:8.2f} {count / seconds:12.3e}")
    nearest, numpy_full = rows[0][2], rows[3][2]
    lines += ["", f"nearest splat / numpy bincount (projection included): {numpy_full / nearest:.2f}x",
              f"full frame, 100,000 particles, bloom + tone map + to numpy: {frame_ms:.1f} ms"]
    return lines
