"""The speed half of the report, and `fx bench step` / `fx bench render`: the engine's step
against a hand-written kernel and NumPy (throughput against N, with the memory-bandwidth bound
measured beside it), and render throughput against NumPy doing the same work. Timings follow
fx.bench.timing: medians of the repeats, min..max as the spread, compilation excluded.
"""

import platform
import statistics

import numpy as np
import taichi as ti

import fx
import render
from fx.bench import baselines, timing

RENDER_SIZE = 512
CAMERA = render.Camera(eye=(0, 0, 5), target=(0, 0, 0), fov=60)


def versions() -> str:
    runtime = fx.runtime.current()
    return (
        f"backend {runtime.backend}, {runtime.precision}, threads {runtime.cpu_threads}, "
        f"taichi {'.'.join(map(str, ti.__version__))}, numpy {np.__version__}, python {platform.python_version()}"
    )


# ------------------------------------------------------------------ the step


def step_table(n: int, steps: int, repeats: int) -> list[str]:
    """`fx bench step`: the engine, the hand kernel with and without the NaN test and NumPy on n
    particles, interleaved, as a printed table with the speed ratios."""
    numpy_steps = max(1, steps // 4)
    hand = baselines.HandKernel(n)
    results = timing.interleaved(
        {
            "engine": (baselines.engine_step(n), steps, True),
            "hand kernel": (hand.step, steps, True),
            "hand, no NaN test": (hand.step_unchecked, steps, True),
            "numpy": (baselines.NumpyStep(n).step, numpy_steps, False),
        },
        repeats,
    )
    lines = [
        f"fx step benchmark: {n:,} particles, gravity + wind + drag, symplectic Euler, h = 1/60 s",
        versions(),
        f"median of {repeats} runs of {steps} steps (numpy: {numpy_steps}), variants interleaved; spread is min..max",
        "",
        f"{'variant':<18} {'ms/step':>9} {'spread':>17} {'particle-steps/s':>17}",
    ]
    medians = {}
    for name, samples in results.items():
        medians[name] = med = statistics.median(samples)
        spread = f"{min(samples) * 1e3:.2f}..{max(samples) * 1e3:.2f}"
        lines.append(f"{name:<18} {med * 1e3:9.3f} {spread:>17} {n / med:17.3e}")
    return lines + [
        "",
        f"engine / hand kernel speed:              {medians['hand kernel'] / medians['engine']:.2f}x",
        f"engine / hand kernel without NaN test:   {medians['hand, no NaN test'] / medians['engine']:.2f}x",
        f"engine / numpy speed:                    {medians['numpy'] / medians['engine']:.1f}x",
        "(the engine tests for NaN/Inf on the last substep of every step; with one substep, on all)",
    ]


def steps_per_run(n: int, particle_steps: float = 2e7) -> int:
    """About `particle_steps` per timed run (2e7: tens of ms, where a run of a few ms is at the mercy
    of one late thread wake-up), between 2 and 500 launches."""
    return max(2, min(500, int(particle_steps // n)))


def throughput(
    sizes, repeats: int, log=print, megabytes: int = baselines.COPY_MEGABYTES, particle_steps: float = 2e7
) -> list[dict]:
    """Particle-steps/s of the engine step, the hand kernel and NumPy against N, each row with the
    bandwidth bound measured in the same repeats: the copies take their turns with the steps, so a
    burst of load from other processes on this shared machine hits the bound and the step alike.

    bound_rate = the better copy's median bandwidth / bytes_per_particle_step()."""
    copies = baselines.CopyBandwidth(megabytes)
    bytes_per = baselines.bytes_per_particle_step(4 if fx.runtime.real() == ti.f32 else 8)
    rows = []
    for n in sizes:
        steps = steps_per_run(n, particle_steps)
        variants = {
            "engine": (baselines.engine_step(n), steps, True),
            "hand kernel": (baselines.HandKernel(n).step, steps, True),
            "numpy": (baselines.NumpyStep(n).step, max(1, steps // 8), False),
            **copies.variants(),
        }
        samples = timing.interleaved(variants, repeats)
        bandwidth = {name: copies.moved / statistics.median(samples.pop(name)) for name in copies.variants()}
        bound = max(bandwidth.values()) / bytes_per
        for name, times in samples.items():
            med = statistics.median(times)
            rows.append(
                dict(
                    variant=name,
                    n=n,
                    ms_per_step=1e3 * med,
                    ms_min=1e3 * min(times),
                    ms_max=1e3 * max(times),
                    rate=n / med,
                    rate_low=n / max(times),
                    rate_high=n / min(times),
                    repeats=repeats,
                    steps_per_run=steps,
                    bound_rate=bound,
                    copy_taichi=bandwidth["copy (taichi)"],
                    copy_numpy=bandwidth["copy (numpy)"],
                    bytes_per_particle_step=bytes_per,
                )
            )
        engine = n / statistics.median(samples["engine"])
        log(
            f"  throughput N={n:>9,}: engine {engine:.3g}/s ({engine / bound:.2f} of the bound), "
            f"numpy {n / statistics.median(samples['numpy']):.3g}/s"
        )
    return rows


# ------------------------------------------------------------------ rendering


def _pool(n: int, seed: int = 0, speed: float = 0.0) -> fx.Particles:
    """n particles in a thin slab that fills the camera's view, at rest or moving at ~`speed` m/s."""
    rng = np.random.default_rng(seed)
    p = fx.Particles(capacity=n)
    p.add(pos=rng.uniform(-2.8, 2.8, (n, 3)) * [1, 1, 0.05], vel=rng.normal(0, speed, (n, 3)) if speed else (0, 0, 0))
    return p


def _strands(strands: int = 2000, nodes: int = 32) -> fx.Particles:
    rng = np.random.default_rng(2)
    roots = rng.uniform(-2.5, 2.5, (strands, 3)) * [1, 1, 0.05]
    hair = fx.Particles(capacity=strands * nodes)
    hair.add(pos=(roots[:, None, :] + np.arange(nodes)[None, :, None] * [0.004, -0.02, 0]).reshape(-1, 3))
    return hair


FRAME_PARTICLES = 100_000


def _frame_case(renderer) -> tuple:
    """A whole frame: 100,000 points with bloom and tone mapping, read back as 8-bit pixels."""
    pool = _pool(FRAME_PARTICLES, seed=3)
    sim = fx.Simulation(pool, forces=[], dt=1 / 30)
    look = render.Look(background_bottom=(0.01, 0.01, 0.02), bloom=0.5, bloom_threshold=0.5)
    view = render.View([render.Points(pool, energy=0.5, radius=0.004)], CAMERA, look)
    scene = fx.Scene([sim])
    return (
        "full frame (bloom, tone map, to numpy)",
        "engine",
        FRAME_PARTICLES,
        lambda: renderer.render(scene, view),
        True,
    )


def _cases(renderer, n: int, extras: bool) -> list[tuple]:
    """(case, variant, count, function, needs ti.sync): the engine's splats, each NumPy splat after
    the engine's of its case, streaks and strands (and `extras`: see render_throughput)."""
    raster = renderer.raster
    cam = CAMERA.packed(RENDER_SIZE, RENDER_SIZE)
    p = _pool(n)
    numpy = baselines.NumpySplat(p.state()["pos"], CAMERA, RENDER_SIZE)
    white = np.ones(3, np.float32)
    focal = CAMERA.focal(RENDER_SIZE) / 5.0  # px per m at the particles' depth

    def splat(radius_px, nearest=False):
        return lambda: raster.points(
            p,
            cam,
            color=white,
            energy=1.0,
            radius=radius_px / focal,
            shutter=0.0,
            streak=False,
            nearest=nearest,
            falloff=0.0,
        )

    streaks = _pool(100_000, seed=1, speed=6.0)  # ~15 px over half a 30 fps frame
    strands, nodes = 2000, 32
    hair = _strands(strands, nodes)
    index = numpy.nearest_index() if extras else None  # projected once, outside the timing
    return [
        ("points, nearest pixel", "engine", n, splat(0.5, nearest=True), True),
        ("points, nearest pixel", "numpy", n, numpy.nearest, False),
        *(
            [("points, nearest pixel", "numpy, index precomputed", n, lambda: numpy.accumulate(index), False)]
            if extras
            else []
        ),
        ("points, bilinear (r < 1 px)", "engine", n, splat(0.5), True),
        ("points, bilinear (r < 1 px)", "numpy", n, numpy.bilinear, False),
        ("points, gaussian (r = 1.5 px)", "engine", n, splat(1.5), True),
        (
            "streaks (~15 px long)",
            "engine",
            100_000,
            lambda: raster.points(
                streaks,
                cam,
                color=white,
                energy=1.0,
                radius=0.5 / focal,
                shutter=0.5 / 30,
                streak=True,
                nearest=False,
                falloff=0.0,
            ),
            True,
        ),
        (
            "strand segments (8 px x 1 px)",
            "engine",
            strands * (nodes - 1),
            lambda: raster.strands(hair, cam, white, white, 1.0, 0.002, nodes, strands),
            True,
        ),
        *([_frame_case(renderer)] if extras else []),
    ]


def render_throughput(repeats: int, n: int = 1_000_000, extras: bool = False) -> list[dict]:
    """Splats/s (n points into 512x512: nearest, bilinear, gaussian), streaks/s, strand segments/s,
    and NumPy doing the same work for nearest and bilinear splats (baselines.NumpySplat). `extras`
    (for `fx bench render`, not the report) adds NumPy's splat from precomputed pixel indices and a
    full frame."""
    rows = []
    for case, variant, count, fn, sync in _cases(render.Renderer(RENDER_SIZE, RENDER_SIZE), n, extras):
        times = timing.timed(fn, repeats, sync)
        med = statistics.median(times)
        rows.append(
            dict(
                case=case,
                variant=variant,
                count=count,
                ms=1e3 * med,
                ms_min=1e3 * min(times),
                ms_max=1e3 * max(times),
                rate=count / med,
                repeats=repeats,
            )
        )
    return rows


def render_table(rows: list[dict]) -> list[str]:
    """`fx bench render`'s printed summary of render_throughput's rows."""
    lines = [
        f"render benchmark: {RENDER_SIZE}x{RENDER_SIZE}, {versions()}, median of {rows[0]['repeats']}",
        "",
        f"{'case':<40} {'variant':<26} {'count':>9} {'ms':>8} {'spread':>15} {'per second':>12}",
    ]
    for r in rows:
        spread = f"{r['ms_min']:.2f}..{r['ms_max']:.2f}"
        lines.append(
            f"{r['case']:<40} {r['variant']:<26} {r['count']:>9,} {r['ms']:8.2f} {spread:>15} {r['rate']:12.3e}"
        )
    nearest = {r["variant"]: r["ms"] for r in rows if r["case"] == "points, nearest pixel"}
    lines += ["", f"nearest splat / numpy (projection included): {nearest['numpy'] / nearest['engine']:.2f}x"]
    frame = [r for r in rows if r["case"].startswith("full frame")]
    if frame:
        lines.append(
            f"full frame, {frame[0]['count']:,} particles, bloom + tone map + to numpy: {frame[0]['ms']:.1f} ms"
        )
    return lines
