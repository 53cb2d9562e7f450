"""Benchmarks. `python -m fx.bench step` times the engine's step against a hand-written Taichi
kernel and a NumPy version of the same arithmetic, in one process.

The scene: N free particles under gravity + wind + linear drag, symplectic Euler, one substep of
1/60 s, with ageing and retirement (life = inf) and the engine's NaN/Inf test, so the engine and
the hand kernel do the same work: read alive, x, v, 1/m, age, life; write x, v, age. A second
hand kernel without the NaN test shows what that test costs; NumPy does the bare arithmetic. Timings exclude JIT compilation (a warm-up
step first), call ti.sync() before reading the clock, and report the median of `repeats` runs
of `steps` steps each, with the spread (min..max).
"""

import argparse
import platform
import statistics
import sys
import time

import numpy as np
import taichi as ti

import fx
from fx.simulation import is_finite

GRAVITY = (0.0, -9.81, 0.0)
WIND = (3.0, 0.0, 1.0)
WIND_RATE = 0.8  # 1/s
DRAG = 0.05  # kg/s
MASS = 0.1  # kg
H = 1.0 / 60.0


def _initial_state(n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    return rng.uniform(-1, 1, (n, 3)), rng.normal(0, 5, (n, 3))


def _engine(n: int):
    pos, vel = _initial_state(n)
    p = fx.Particles(capacity=n)
    p.add(pos=pos, vel=vel, mass=MASS)
    forces = [fx.Gravity(GRAVITY), fx.Wind(WIND, coupling=WIND_RATE), fx.Drag(DRAG)]
    sim = fx.Simulation(p, forces=forces, integrator=fx.SymplecticEuler(), dt=H)
    return sim.step


@ti.data_oriented
class _HandKernel:
    """The same step written as one flat kernel, by hand."""

    def __init__(self, n: int):
        real = fx.runtime.real()
        pos, vel = _initial_state(n)
        self.x = ti.Vector.field(3, real, n)
        self.v = ti.Vector.field(3, real, n)
        self.inv_m = ti.field(real, n)
        self.age = ti.field(real, n)
        self.life = ti.field(real, n)
        self.alive = ti.field(ti.u8, n)
        self.flagged = ti.field(ti.i32, ())
        np_real = np.float64 if real == ti.f64 else np.float32
        self.x.from_numpy(pos.astype(np_real))
        self.v.from_numpy(vel.astype(np_real))
        self.inv_m.fill(1.0 / MASS)
        self.life.fill(float("inf"))
        self.alive.fill(1)

    @ti.kernel
    def step(self):
        """With the engine's NaN/Inf test: keep the old state and flag the particle if not finite."""
        g = ti.Vector(GRAVITY)
        w = ti.Vector(WIND)
        for i in self.x:
            if self.alive[i]:
                x, v = self.x[i], self.v[i]
                a = g + WIND_RATE * (w - v) + self.inv_m[i] * (-DRAG * v)
                v_new = v + H * a
                x_new = x + H * v_new
                bad = 0
                if is_finite(x_new.sum() + v_new.sum()):
                    self.x[i], self.v[i] = x_new, v_new
                else:
                    bad = (0 if is_finite(x_new.sum()) else 1) + (0 if is_finite(v_new.sum()) else 2)
                    if bad == 0:
                        self.x[i], self.v[i] = x_new, v_new
                self.age[i] += H
                if self.age[i] + 1e-3 * H >= self.life[i]:
                    self.alive[i] = ti.u8(0)
                elif bad != 0:
                    self.alive[i] |= ti.cast(bad << 1, ti.u8)
                    ti.atomic_add(self.flagged[None], 1)

    @ti.kernel
    def step_unchecked(self):
        """The bare arithmetic: no NaN/Inf test."""
        g = ti.Vector(GRAVITY)
        w = ti.Vector(WIND)
        for i in self.x:
            if self.alive[i]:
                v = self.v[i]
                a = g + WIND_RATE * (w - v) + self.inv_m[i] * (-DRAG * v)
                v += H * a
                self.v[i] = v
                self.x[i] += H * v
                self.age[i] += H
                if self.age[i] + 1e-3 * H >= self.life[i]:
                    self.alive[i] = ti.u8(0)


class _NumpyStep:
    """The same step in NumPy (float32 like the default fields, updated in place)."""

    def __init__(self, n: int):
        pos, vel = _initial_state(n)
        self.x, self.v = pos.astype(np.float32), vel.astype(np.float32)
        self.inv_m = np.full(n, 1.0 / MASS, np.float32)
        self.age = np.zeros(n, np.float32)
        self.life = np.full(n, np.inf, np.float32)
        self.alive = np.ones(n, bool)
        self.g, self.w = np.float32(GRAVITY), np.float32(WIND)

    def step(self):
        live = self.alive
        v = self.v[live]
        a = self.g + np.float32(WIND_RATE) * (self.w - v) - np.float32(DRAG) * self.inv_m[live, None] * v
        v += np.float32(H) * a
        self.v[live] = v
        self.x[live] += np.float32(H) * v
        self.age[live] += np.float32(H)
        self.alive &= self.age + np.float32(1e-3 * H) < self.life


def _time_interleaved(variants: dict, repeats: int) -> dict:
    """Seconds per step for each variant, one value per repeat.

    variants: name -> (step function, steps per run, needs ti.sync). The variants take turns
    within each repeat, in an order rotated every repeat (whichever runs right after the NumPy
    variant was measured 10-40 % slower: its memory traffic and page faults linger), so a burst
    of load from other processes hits them alike; and each run
    starts with one untimed step, so no variant pays for the caches another one emptied (and the
    first of all pays the JIT compilation there).
    """
    samples = {name: [] for name in variants}
    names = list(variants)
    for repeat in range(repeats):
        shift = repeat % len(names)
        for name in names[shift:] + names[:shift]:
            step, steps, sync = variants[name]
            step()
            if sync:
                ti.sync()
            start = time.perf_counter()
            for _ in range(steps):
                step()
            if sync:
                ti.sync()
            samples[name].append((time.perf_counter() - start) / steps)
    return samples


def bench_step(n: int, steps: int, repeats: int) -> dict:
    """Print the step benchmark's table and return the median seconds per step of each variant."""
    runtime = fx.runtime.ensure_init()
    numpy_steps = max(1, steps // 4)
    hand = _HandKernel(n)
    results = _time_interleaved({
        "engine": (_engine(n), steps, True),
        "hand kernel": (hand.step, steps, True),
        "hand, no NaN test": (hand.step_unchecked, steps, True),
        "numpy": (_NumpyStep(n).step, numpy_steps, False),
    }, repeats)
    lines = [
        f"fx step benchmark: {n:,} particles, gravity + wind + drag, symplectic Euler, h = 1/60 s",
        f"backend {runtime.backend}, {runtime.precision}, threads {runtime.cpu_threads}, "
        f"taichi {'.'.join(map(str, ti.__version__))}, numpy {np.__version__}, python {platform.python_version()}",
        f"median of {repeats} runs of {steps} steps (numpy: {numpy_steps}), variants interleaved; spread is min..max",
        "",
        f"{'variant':<18} {'ms/step':>9} {'spread':>17} {'particle-steps/s':>17}",
    ]
    medians = {}
    for name, samples in results.items():
        med = statistics.median(samples)
        medians[name] = med
        spread = f"{min(samples) * 1e3:.2f}..{max(samples) * 1e3:.2f}"
        lines.append(f"{name:<18} {med * 1e3:9.3f} {spread:>17} {n / med:17.3e}")
    lines += [
        "",
        f"engine / hand kernel speed:              {medians['hand kernel'] / medians['engine']:.2f}x",
        f"engine / hand kernel without NaN test:   {medians['hand, no NaN test'] / medians['engine']:.2f}x",
        f"engine / numpy speed:                    {medians['numpy'] / medians['engine']:.1f}x",
        "(the engine tests for NaN/Inf on the last substep of every step; with one substep, on all)",
    ]
    print("\n".join(lines))
    return medians


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m fx.bench", description=__doc__.split("\n\n")[0])
    commands = parser.add_subparsers(dest="command", required=True)
    step = commands.add_parser("step", help="engine step vs hand kernel vs NumPy")
    step.add_argument("--particles", type=int, default=1_000_000)
    step.add_argument("--steps", type=int, default=20)
    step.add_argument("--repeats", type=int, default=15)
    step.add_argument("--threads", type=int, default=None)
    integrators = commands.add_parser("integrators", help="particle-steps/s per integrator; strand speed vs error")
    integrators.add_argument("--particles", type=int, default=1_000_000)
    integrators.add_argument("--steps", type=int, default=10)
    integrators.add_argument("--repeats", type=int, default=7)
    integrators.add_argument("--threads", type=int, default=None)
    rendering = commands.add_parser("render", help="splats, streaks, strands and a full frame vs NumPy")
    rendering.add_argument("--repeats", type=int, default=7)
    rendering.add_argument("--threads", type=int, default=None)
    report = commands.add_parser("report", help="the whole speed-vs-error report (what `fx bench` runs)")
    report.add_argument("-o", "--out", default="out/bench")
    report.add_argument("--quick", action="store_true")
    report.add_argument("--arch", choices=("cpu", "gpu"), default="cpu")
    report.add_argument("--threads", type=int, default=None)
    args = parser.parse_args(argv)
    for name in ("particles", "steps", "repeats"):
        if getattr(args, name, 1) < 1:
            print(f"fx bench: error: --{name}={getattr(args, name)} is not allowed; use an integer >= 1", file=sys.stderr)
            return 2
    try:
        if args.command == "report":
            from fx import bench_report

            bench_report.run(args.out, quick=args.quick, arch=args.arch, threads=args.threads)
            return 0
        fx.init(threads=args.threads)
        if args.command == "step":
            bench_step(args.particles, args.steps, args.repeats)
        elif args.command == "render":
            from render import bench as render_bench

            print("\n".join(render_bench.run(args.repeats)))
        else:
            from fx import bench_integrators

            runtime = fx.runtime.current()
            print(f"backend {runtime.backend}, {runtime.precision}, taichi {'.'.join(map(str, ti.__version__))}")
            print("\n".join(bench_integrators.free_particles(args.particles, args.repeats)))
            print()
            print("\n".join(bench_integrators.strands()))
    except fx.FxError as error:
        print(f"fx bench: error: {error}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
