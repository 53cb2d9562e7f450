"""The `fx` command line. Bad input gets one line on stderr and exit code 2, never a traceback,
and no output file is created."""

import argparse
import sys
import time
from pathlib import Path

import fx
from fx import interrupts, validate
from fx.errors import FxError, ParameterError


class _Parser(argparse.ArgumentParser):
    """argparse, but its errors are one line and exit code 2 like every other fx error."""

    def error(self, message):
        if message.endswith("expected one argument"):  # e.g. --size -64x48: argparse took the value for an option
            message += "; write a value that starts with '-' as --option=value"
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


def _preset_arguments(parser) -> None:
    """What picks a scene: the preset, its parameters, seed, frame rate, backend and integrator."""
    parser.add_argument("preset")
    parser.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                        help="override a parameter (repeatable), e.g. --set burst.count=400")
    parser.add_argument("--params", metavar="FILE.toml", help="parameters from a TOML file (before --set)")
    parser.add_argument("--fps", type=float, default=30.0, help="frames per second (default 30)")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    parser.add_argument("--arch", choices=("cpu", "gpu"), default="cpu", help="Taichi backend (default cpu)")
    parser.add_argument("--integrator", help="replace the preset's integrator: euler, symplectic_euler, midpoint, "
                                             "rk4, exponential, xpbd")


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="fx", description="Headless particle-effects simulator: render presets to GIF/MP4/PNG.")
    parser.add_argument("--version", action="version", version=f"fx {fx.__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    commands.required = True
    commands.add_parser("list", help="list the effect presets, one per line")
    show = commands.add_parser("show", help="a preset's parameters: name, default, unit, range, help")
    show.add_argument("preset")
    rend = commands.add_parser("render", help="simulate and render a preset to a file")
    _preset_arguments(rend)
    rend.add_argument("--frames", type=int, help="frames to render (default: the preset's)")
    rend.add_argument("--size", type=_size, default=(512, 384), help="WIDTHxHEIGHT (default 512x384)")
    rend.add_argument("-o", "--out", help="output .gif, .mp4, .webp or .png (default out/PRESET.gif)")
    rend.add_argument("--verbose", action="store_true", help="print the time split: simulate, render, encode")
    snap = commands.add_parser("snapshot", help="simulate a preset to a frame and save its state (.npz)")
    _preset_arguments(snap)
    snap.add_argument("--frame", type=int, required=True, help="frames to simulate before the snapshot (0 = as built)")
    snap.add_argument("-o", "--out", help="output .npz (default out/PRESET-frameN.npz)")
    diff = commands.add_parser("diff", help="compare two snapshots by particle id; exit 0 equal, 1 different")
    diff.add_argument("a", help="snapshot .npz (compared)")
    diff.add_argument("b", help="snapshot .npz (the reference)")
    diff.add_argument("--atol", type=float, default=0.0, help="absolute tolerance (default 0: bit for bit)")
    diff.add_argument("--rtol", type=float, default=0.0, help="relative tolerance, of |b| (default 0)")
    from fx import sweep

    sweep.add_arguments(commands.add_parser("sweep", help="render a grid of parameter values and seeds as a "
                                                          "contact sheet"), _size)
    from fx import bench

    bench.add_arguments(commands.add_parser("bench", help="the speed-vs-error report (report.md, PNG plots, CSV), "
                                                          "or one benchmark: " + ", ".join(bench.BENCHMARKS)), _size)
    return parser


def _check_preset_arguments(args) -> None:
    """Everything but the parameters, checked before any work (one line each)."""
    import effects

    effects.module(args.preset)  # unknown preset: one line before anything else
    if not 1.0 <= args.fps <= 240.0:
        raise ParameterError(f"--fps {args.fps:g} is out of range; use 1 to 240")
    validate.seed("--seed", args.seed)
    if args.integrator is not None:
        from fx.integrators import INTEGRATORS

        validate.choice("--integrator", args.integrator, tuple(INTEGRATORS))


def _output(args, default: Path) -> Path:
    if args.out is not None and not args.out.strip():
        raise ParameterError(f"-o '' is not allowed; give a file name such as {default}")
    out = Path(args.out) if args.out else default
    if args.out is None:
        out.parent.mkdir(exist_ok=True)
    return out


def _parameters(args):
    """The preset's validated parameters: defaults <- --params TOML <- --set."""
    import effects
    from fx import params

    toml = params.load_toml(args.params) if args.params else None
    return effects.parameters(args.preset, toml=toml, sets=args.sets)


def _scene(args, parameters):
    """The preset's scene (fx.init first: the backend and seed the user chose)."""
    import effects

    fx.init(arch=args.arch, seed=args.seed)
    integrator = None
    if args.integrator is not None:
        from fx.integrators import INTEGRATORS

        integrator = INTEGRATORS[args.integrator]()
    return effects.build_from(args.preset, parameters, seed=args.seed, fps=args.fps, integrator=integrator)


def _render(args) -> int:
    import effects
    import render
    from render.animate import check_memory

    _check_preset_arguments(args)
    frames = effects.default_frames(args.preset) if args.frames is None else args.frames
    if frames < 1 or frames > 100_000:
        raise ParameterError(f"--frames {frames} is out of range; use 1 to 100000")
    parameters = _parameters(args)
    out = _output(args, Path("out") / f"{args.preset}.gif")
    render.writers.check_output(out)
    check_memory(frames, args.size)
    start = time.perf_counter()
    scene = _scene(args, parameters)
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


def _snapshot(args) -> int:
    _check_preset_arguments(args)
    if not 0 <= args.frame <= 100_000:
        raise ParameterError(f"--frame {args.frame} is out of range; use 0 to 100000")
    parameters = _parameters(args)
    out = _output(args, Path("out") / f"{args.preset}-frame{args.frame}.npz")
    from fx import snapshot

    snapshot.check_output(out)
    scene = _scene(args, parameters)
    for _ in range(args.frame):
        scene.advance()
    snap = scene.snapshot()
    fx.save(snap, out)
    counts = ", ".join(f"{name} {int(pool.columns['alive'].astype(bool).sum())}" for name, pool in snap.pools.items())
    print(f"wrote {out}: {args.preset} at frame {args.frame} (t = {scene.time:.4g} s), particles: {counts}")
    return 0


def _diff(args) -> int:
    report = fx.compare(args.a, args.b, atol=validate.scalar("--atol", args.atol, low=0.0),
                        rtol=validate.scalar("--rtol", args.rtol, low=0.0))
    print(report)
    return 0 if report.equal else 1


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
        with interrupts.sigterm_raises():
            return _run(args)
    except FxError as error:
        print(f"fx: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("fx: interrupted; nothing was written", file=sys.stderr)
        return interrupts.EXIT_INTERRUPTED
    except interrupts.Terminated:
        print("fx: terminated; nothing was written", file=sys.stderr)
        return interrupts.EXIT_TERMINATED


def _run(args) -> int:
    if args.command == "list":
        import effects

        for name in effects.names():
            print(f"{name:<12} {effects.describe(name)}")
        return 0
    if args.command == "show":
        return _show(args)
    if args.command == "render":
        return _render(args)
    if args.command == "snapshot":
        return _snapshot(args)
    if args.command == "diff":
        return _diff(args)
    if args.command == "sweep":
        from fx import sweep

        return sweep.main(args)
    if args.command == "bench":
        from fx import bench

        return bench.main(args)
    return 0
