"""Benchmarks: `python -m fx.bench step|integrators|render|report`."""

import argparse
import sys

import taichi as ti

import fx
from fx.bench import baselines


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
            from fx.bench import report

            report.run(args.out, quick=args.quick, arch=args.arch, threads=args.threads)
            return 0
        fx.init(threads=args.threads)
        if args.command == "step":
            baselines.bench_step(args.particles, args.steps, args.repeats)
        elif args.command == "render":
            from render import bench as render_bench

            print("\n".join(render_bench.run(args.repeats)))
        else:
            from fx.bench import integrators as bench_integrators

            runtime = fx.runtime.current()
            print(f"backend {runtime.backend}, {runtime.precision}, taichi {'.'.join(map(str, ti.__version__))}")
            print("\n".join(bench_integrators.free_particles(args.particles, args.repeats)))
            print()
            print("\n".join(bench_integrators.strands()))
    except fx.FxError as error:
        print(f"fx bench: error: {error}", file=sys.stderr)
        return 2
    return 0

