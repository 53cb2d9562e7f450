"""The speed half of the report: step throughput against N with a memory-bandwidth bound, and
render throughput against NumPy (numerics.md section 3.7).

Timing protocol (every number here): one untimed call first (it pays the JIT compilation),
ti.sync() before each clock read, the median of `repeats` >= 5 runs with min..max as the spread;
the engine, hand-kernel and NumPy variants take turns within each repeat (fx.bench._time_interleaved).
"""

import statistics
import time

import numpy as np
import taichi as ti

import fx
from fx.bench import baselines as bench

# The engine's free-particle step (symplectic Euler, fx.bench's scene) reads alive (u8), pos, vel,
# inv_mass, age, life and writes pos, vel, age (the per-frame sentinel reads one counter, not the
# particles). Every line it writes was read first, so there is no extra write-allocate traffic.
def particle_bytes(real_bytes: int = 4) -> int:
    """Bytes of each particle the step reads: alive, pos, vel, inv_mass, age, life (f32: 37)."""
    return 1 + 3 * real_bytes + 3 * real_bytes + 3 * real_bytes


def bytes_per_particle_step(real_bytes: int = 4) -> int:
    """Bytes each particle's step must move between memory and the cores (f32: 65)."""
    write = 3 * real_bytes + 3 * real_bytes + real_bytes
    return particle_bytes(real_bytes) + write


@ti.kernel
def _copy(dst: ti.template(), src: ti.template()):
    for i in src:
        dst[i] = src[i]


COPY_MEGABYTES = 256  # large enough to leave the cache on most machines


class CopyBandwidth:
    """Two copies of a `megabytes` buffer, for the bound: NumPy's (libc memcpy, one core, streaming
    stores) and a Taichi kernel on every core, moving 16-byte vectors (a copy of single floats is
    limited by the loop's per-element cost, not by memory: it measured 6-14 GB/s against 17-24).
    Each copy moves 2 x megabytes (read + write counted)."""

    def __init__(self, megabytes: int = COPY_MEGABYTES):
        n = megabytes * 2**20 // 16
        self.moved = 2 * 16 * n
        self.src, self.dst = ti.Vector.field(4, ti.f32, n), ti.Vector.field(4, ti.f32, n)
        self.src.fill(1.0)
        self.a = np.ones(4 * n, np.float32)
        self.b = np.empty_like(self.a)

    def variants(self) -> dict:
        """name -> (copy function, copies per run, needs ti.sync), for fx.bench._time_interleaved."""
        return {"copy (taichi)": (lambda: _copy(self.dst, self.src), 3, True),
                "copy (numpy)": (lambda: np.copyto(self.b, self.a), 3, False)}


def steps_per_run(n: int, particle_steps: float = 2e7) -> int:
    """About `particle_steps` per timed run (2e7: tens of ms, where a run of a few ms is at the mercy
    of one late thread wake-up), between 2 and 500 launches."""
    return max(2, min(500, int(particle_steps // n)))


def throughput(sizes, repeats: int, log=print, megabytes: int = COPY_MEGABYTES,
               particle_steps: float = 2e7) -> list[dict]:
    """Particle-steps/s of the engine step, the hand kernel and NumPy against N, each row with the
    bandwidth bound measured in the same repeats: the copies take their turns with the steps, so a
    burst of load from other processes on this shared machine hits the bound and the step alike.

    bound_rate = the better copy's median bandwidth / bytes_per_particle_step()."""
    copies = CopyBandwidth(megabytes)
    bytes_per = bytes_per_particle_step(4 if fx.runtime.real() == ti.f32 else 8)
    rows = []
    for n in sizes:
        steps = steps_per_run(n, particle_steps)
        hand = bench._HandKernel(n)
        variants = {"engine": (bench._engine(n), steps, True), "hand kernel": (hand.step, steps, True),
                    "numpy": (bench._NumpyStep(n).step, max(1, steps // 8), False), **copies.variants()}
        samples = bench._time_interleaved(variants, repeats)
        bandwidth = {name: copies.moved / statistics.median(samples.pop(name)) for name in copies.variants()}
        bound = max(bandwidth.values()) / bytes_per
        for name, times in samples.items():
            med = statistics.median(times)
            rows.append(dict(variant=name, n=n, ms_per_step=1e3 * med, ms_min=1e3 * min(times), ms_max=1e3 * max(times),
                             rate=n / med, rate_low=n / max(times), rate_high=n / min(times), repeats=repeats,
                             steps_per_run=steps, bound_rate=bound, copy_taichi=bandwidth["copy (taichi)"],
                             copy_numpy=bandwidth["copy (numpy)"], bytes_per_particle_step=bytes_per))
        engine = n / statistics.median(samples["engine"])
        log(f"  throughput N={n:>9,}: engine {engine:.3g}/s ({engine / bound:.2f} of the bound), "
            f"numpy {n / statistics.median(samples['numpy']):.3g}/s")
        del hand, variants
    return rows


def timed(fn, repeats: int, sync: bool = True) -> list:
    """Seconds of `repeats` calls of fn after one untimed call (JIT compilation), each ending with
    ti.sync() when `sync` (kernels run asynchronously)."""
    fn()
    if sync:
        ti.sync()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        if sync:
            ti.sync()
        times.append(time.perf_counter() - start)
    return times


def render_throughput(repeats: int, n: int = 1_000_000) -> list[dict]:
    """Splats/s (1e6 points into 512x512: nearest, bilinear, gaussian), streaks/s, strand
    segments/s, and NumPy doing the same work for nearest and bilinear splats: the perspective
    projection, the in-frame test and the accumulation (np.bincount, one per tap, times the
    layer colour), in float32 from a positions array."""
    import render
    from render import bench as rbench

    size = rbench.SIZE
    camera = rbench.CAMERA
    raster = render.Renderer(size, size).raster
    cam = camera.packed(size, size)
    p = rbench._pool(n)
    white = np.ones(3, np.float32)
    focal = camera.focal(size) / 5.0  # px per m at the particles' depth

    def splat(radius_px, nearest=False):
        return lambda: raster.points(p, cam, white, 1.0, radius_px / focal, 0.0, False, False, False, nearest, 0.0)

    pos = p.state()["pos"].astype(np.float32)
    basis = np.stack([np.asarray(v, np.float32) for v in camera.basis()], axis=1)  # right, up, forward
    eye, f_px = np.asarray(camera.eye, np.float32), np.float32(camera.focal(size))

    def project():
        d = (pos - eye) @ basis
        scale = f_px / d[:, 2]
        return np.float32(size / 2) + scale * d[:, 0], np.float32(size / 2) + scale * d[:, 1], d[:, 2] > 0

    def numpy_nearest():
        x, y, front = project()
        i, j = x.astype(np.int32), y.astype(np.int32)
        keep = front & (i >= 0) & (i < size) & (j >= 0) & (j < size)
        return np.bincount((i * size + j)[keep], minlength=size * size)[:, None] * white

    def numpy_bilinear():
        x, y, front = project()
        x, y = x - 0.5, y - 0.5
        i0, j0 = np.floor(x).astype(np.int32), np.floor(y).astype(np.int32)
        fx_, fy_ = x - i0, y - j0
        total = np.zeros(size * size)
        for di in (0, 1):
            for dj in (0, 1):
                i, j = i0 + di, j0 + dj
                w = (fx_ if di else 1 - fx_) * (fy_ if dj else 1 - fy_)
                keep = front & (i >= 0) & (i < size) & (j >= 0) & (j < size)
                total += np.bincount((i * size + j)[keep], w[keep], minlength=size * size)
        return total[:, None] * white

    streaks = rbench._pool(100_000, seed=1, speed=6.0)  # ~15 px over half a 30 fps frame
    strands, nodes = 2000, 32
    rng = np.random.default_rng(2)
    roots = rng.uniform(-2.5, 2.5, (strands, 3)) * [1, 1, 0.05]
    hair = fx.Particles(capacity=strands * nodes)
    hair.add(pos=(roots[:, None, :] + np.arange(nodes)[None, :, None] * [0.004, -0.02, 0]).reshape(-1, 3))
    cases = [
        ("points, nearest pixel", "engine", n, splat(0.5, nearest=True), True),
        ("points, nearest pixel", "numpy", n, numpy_nearest, False),
        ("points, bilinear (r < 1 px)", "engine", n, splat(0.5), True),
        ("points, bilinear (r < 1 px)", "numpy", n, numpy_bilinear, False),
        ("points, gaussian (r = 1.5 px)", "engine", n, splat(1.5), True),
        ("streaks (~15 px long)", "engine", 100_000,
         lambda: raster.points(streaks, cam, white, 1.0, 0.5 / focal, 0.5 / 30, False, False, True, False, 0.0), True),
        ("strand segments (8 px x 1 px)", "engine", strands * (nodes - 1),
         lambda: raster.strands(hair, cam, white, white, 1.0, 0.002, nodes, strands), True),
    ]
    rows = []
    for case, variant, count, fn, sync in cases:
        times = timed(fn, repeats, sync)
        med = statistics.median(times)
        rows.append(dict(case=case, variant=variant, count=count, ms=1e3 * med, ms_min=1e3 * min(times),
                         ms_max=1e3 * max(times), rate=count / med, repeats=repeats))
    return rows
