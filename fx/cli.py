"""The `fx` command line. Bad input gets one line on stderr and exit code 2, never a traceback,
and no output file is created."""

import argparse
import sys
import time
from pathlib import Path

import fx
from fx import validate
from fx.errors import FxError, ParameterError


class _Parser(argparse.ArgumentParser):
    """argparse, but its errors are one line and exit code 2 like every other fx error."""

    def error(self, message):
        print(f"fx: error: {message}", file=sys.stderr)
        raise SystemExit(2)


def _size(text: str):
    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--size {text!r} is not allowed; use WIDTHxHEIGHT, e.g. 640x360") from None
    if not (16 <= width <= 4096 and 16 <= height <= 4096):
        raise argparse.ArgumentTypeError(f"--size {text!r} is out of range; each side from 16 to 4096 pixels")
    return width, height


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="fx", description="Headless particle-effects simulator: render presets to GIF/MP4/PNG.")
    parser.add_argument("--version", action="version", version=f"fx {fx.__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    commands.required = True
    commands.add_parser("list", help="list the effect presets, one per line")
    show = commands.add_parser("show", help="a preset's parameters: name, default, unit, range, help")
    show.add_argument("preset")
    rend = commands.add_parser("render", help="simulate and render a preset to a file")
    rend.add_argument("preset")
    rend.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                      help="override a parameter (repeatable), e.g. --set burst.count=400")
    rend.add_argument("--params", metavar="FILE.toml", help="parameters from a TOML file (before --set)")
    rend.add_argument("--frames", type=int, help="frames to render (default: the preset's)")
    rend.add_argument("--fps", type=float, default=30.0, help="frames per second (default 30)")
    rend.add_argument("--size", type=_size, default=(512, 384), help="WIDTHxHEIGHT (default 512x384)")
    rend.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    rend.add_argument("--arch", choices=("cpu", "gpu"), default="cpu", help="Taichi backend (default cpu)")
    rend.add_argument("--integrator", help="replace the preset's integrator: euler, symplectic_euler, midpoint, "
                                           "rk4, exponential, xpbd")
    rend.add_argument("-o", "--out", help="output .gif, .mp4, .webp or .png (default out/PRESET.gif)")
    rend.add_argument("--verbose", action="store_true", help="print the time split: simulate, render, encode")
    from fx import sweep

    sweep.add_arguments(commands.add_parser("sweep", help="render a grid of parameter values and seeds as a "
                                                          "contact sheet"), _size)
    bench = commands.add_parser("bench", help="time the engine's step against a hand kernel and NumPy")
    bench.add_argument("--particles", type=int, default=1_000_000, help="particle count (default 1e6)")
    bench.add_argument("--repeats", type=int, default=15, help="timed runs per variant (default 15)")
    return parser


def _render(args) -> int:
    import effects
    import render
    from fx import params

    effects.module(args.preset)  # unknown preset: one line before anything else
    frames = effects.default_frames(args.preset) if args.frames is None else args.frames
    if frames < 1 or frames > 100_000:
        raise ParameterError(f"--frames {frames} is out of range; use 1 to 100000")
    if not 1.0 <= args.fps <= 240.0:
        raise ParameterError(f"--fps {args.fps:g} is out of range; use 1 to 240")
    validate.seed("--seed", args.seed)
    if args.out is not None and not args.out.strip():
        raise ParameterError("-o '' is not allowed; give a file name such as out/rain.gif")
    out = Path(args.out) if args.out else Path("out") / f"{args.preset}.gif"
    if args.out is None:
        out.parent.mkdir(exist_ok=True)
    render.writers.check_output(out)
    toml = params.load_toml(args.params) if args.params else None
    parameters = effects.parameters(args.preset, toml=toml, sets=args.sets)
    fx.init(arch=args.arch, seed=args.seed)
    start = time.perf_counter()
    integrator = None
    if args.integrator is not None:
        from fx.integrators import INTEGRATORS

        validate.choice("--integrator", args.integrator, tuple(INTEGRATORS))
        integrator = INTEGRATORS[args.integrator]()
    scene = effects.module(args.preset).build(parameters, seed=args.seed, fps=args.fps, integrator=integrator)
    built = time.perf_counter() - start
    timings = render.animate(scene, frames, out, size=args.size, fps=args.fps)
    files = timings["files"]
    where = str(files[0]) if len(files) == 1 else f"{files[0]} ... {files[-1].name} ({len(files)} files)"
    played = ""
    if out.suffix.lower() == ".gif":
        delay = render.writers.gif_delay_ms(args.fps)
        if abs(delay - 1000.0 / args.fps) > 0.5:
            played = f" (GIF stores {delay} ms a frame, so it plays at {1000.0 / delay:.3g} fps)"
    print(f"wrote {where}: {frames} frames, {args.size[0]}x{args.size[1]}, {args.fps:g} fps{played}")
    if scene.dropped:
        print(f"fx: note: {scene.dropped} particles were not spawned because a pool was full", file=sys.stderr)
    if args.verbose:
        total = time.perf_counter() - start
        other = total - built - timings["simulate"] - timings["render"] - timings["encode"]
        print(f"build {built:.2f} s, simulate {timings['simulate']:.2f} s, render {timings['render']:.2f} s, "
              f"encode {timings['encode']:.2f} s, compiling and other {other:.2f} s, total {total:.2f} s "
              f"(after start-up)")
    return 0


def _show(args) -> int:
    import effects
    from fx import params

    model = effects.model(args.preset)
    print(f"{args.preset}: {effects.describe(args.preset)}")
    table = [("name", "default", "unit", "range", "help")] + [
        (name, str(default), unit, span, help) for name, default, unit, span, help in params.rows(model)]
    widths = [max(len(row[k]) for row in table) for k in range(4)]
    for row in table:
        print("  ".join(cell.ljust(widths[k]) for k, cell in enumerate(row[:4])) + "  " + row[4])
    return 0


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.command == "list":
            import effects

            for name in effects.names():
                print(f"{name:<12} {effects.describe(name)}")
            return 0
        if args.command == "show":
            return _show(args)
        if args.command == "render":
            return _render(args)
        if args.command == "sweep":
            from fx import sweep

            return sweep.main(args)
        if args.command == "bench":
            from fx import bench

            return bench.main(["step", "--particles", str(args.particles), "--repeats", str(args.repeats)])
    except FxError as error:
        print(f"fx: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("fx: interrupted", file=sys.stderr)
        return 130
    return 0
