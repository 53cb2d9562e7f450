"""The `fx` command line. Bad input gets one line on stderr and exit code 2, never a traceback,
and nothing is written: no file, not even the default out/ folder, until every check has passed."""

import argparse
import os
import sys
import time
from pathlib import Path

import fx
from fx import arguments, interrupts, validate
from fx.errors import FxError, ParameterError
from fx.files import OUT
from fx.scene import DEFAULT_SIZE, MAX_FPS, MAX_FRAMES


class _Parser(argparse.ArgumentParser):
    """argparse, but its errors are one line and exit code 2 like every other fx error, and no
    option is guessed from an abbreviation (--frame must not be read as --frames)."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)

    def error(self, message):
        if message.endswith("expected one argument"):  # e.g. --size -64x48: argparse took the value for an option
            message += "; write a value that starts with '-' as --option=value"
        if message.endswith("required: COMMAND"):  # plain `fx`: say what the commands are
            message += f"; one of {', '.join(COMMANDS)} (fx --help says what each does)"
        print(f"fx: error: {message}", file=sys.stderr)
        raise SystemExit(2)


def size_type(text: str):
    """WIDTHxHEIGHT, each side 16 to 4096 pixels."""
    try:
        width, height = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed; use WIDTHxHEIGHT, e.g. 640x360") from None
    if not (16 <= width <= 4096 and 16 <= height <= 4096):
        raise argparse.ArgumentTypeError(f"{text!r} is out of range; each side from 16 to 4096 pixels")
    return width, height


def _preset_arguments(parser) -> None:
    """What picks a scene: the preset, its parameters, seed, frame rate, backend and integrator."""
    parser.add_argument("preset", help="a preset (fx list) or the path of your own effect file (.py)")
    parser.add_argument(
        "--set",
        dest="sets",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a parameter (repeatable; wins over --params), e.g. --set burst.count=400; a list as "
        "--set burst.patterns=peony,ring",
    )
    parser.add_argument("--params", metavar="FILE.toml", help="parameters from a TOML file (--set wins over it)")
    parser.add_argument("--fps", type=arguments.number, default=30.0, help="frames per second (default 30)")
    parser.add_argument("--seed", type=arguments.whole, default=0, help="random seed (default 0)")
    parser.add_argument("--arch", choices=("cpu", "gpu"), default="cpu", help="Taichi backend (default cpu)")
    parser.add_argument(
        "--integrator",
        help="replace the preset's integrator: euler, symplectic_euler, midpoint, rk4, exponential, xpbd",
    )


def parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="fx", description="Headless particle-effects simulator: render presets to GIF, MP4, WebP or PNG."
    )
    parser.add_argument("--version", action="version", version=f"fx {fx.__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    commands.required = True
    commands.add_parser("list", help="list the effect presets, one per line")
    show = commands.add_parser("show", help="a preset's parameters: name, default, unit, range, help")
    show.add_argument("preset", help="a preset (fx list) or the path of your own effect file (.py)")
    rend = commands.add_parser("render", help="simulate and render a preset to a file")
    _preset_arguments(rend)
    frames = rend.add_mutually_exclusive_group()
    frames.add_argument("--frames", type=arguments.whole, help="frames to render (default: the preset's)")
    frames.add_argument("--frame", type=arguments.whole, help="write one PNG still of the state after this many frames")
    default_size = "x".join(map(str, DEFAULT_SIZE))
    rend.add_argument("--size", type=size_type, default=DEFAULT_SIZE, help=f"WIDTHxHEIGHT (default {default_size})")
    rend.add_argument(
        "-o",
        "--out",
        help="output .gif, .mp4, .webp or .png, replaced whole when the render is done (default out/PRESET.gif, or "
        "out/PRESET-frameK.png with --frame); a .png of several frames is a sequence NAME_0000.png, NAME_0001.png ...",
    )
    rend.add_argument("--verbose", action="store_true", help="print the time split: build, simulate, render, encode")
    rend.add_argument(
        "--watch",
        action="store_true",
        help="stay warm and render again whenever the --params file or the effect file is saved (Ctrl-C stops)",
    )
    snap = commands.add_parser("snapshot", help="simulate a preset to a frame and save its state (.npz)")
    _preset_arguments(snap)
    snap.add_argument(
        "--frame", type=arguments.whole, required=True, help="frames to simulate before the snapshot (0 = as built)"
    )
    snap.add_argument("-o", "--out", help="output .npz (default out/PRESET-frameN.npz)")
    diff = commands.add_parser("diff", help="compare two snapshots by particle id; exit 0 equal, 1 different")
    diff.add_argument("a", help="snapshot .npz (compared)")
    diff.add_argument("b", help="snapshot .npz (the reference)")
    diff.add_argument("--atol", type=arguments.number, default=0.0, help="absolute tolerance (default 0: bit for bit)")
    diff.add_argument("--rtol", type=arguments.number, default=0.0, help="relative tolerance, of |b| (default 0)")
    from fx import sweep

    sweep.add_arguments(
        commands.add_parser("sweep", help="render a grid of parameter values and seeds as a contact sheet"), size_type
    )
    from fx import studio

    studio.add_arguments(
        commands.add_parser("studio", help="tweak an effect in the browser and watch it change (the studio extra)")
    )
    from fx import bench

    bench.add_arguments(
        commands.add_parser(
            "bench",
            help="the speed-vs-error report (report.md, PNG plots, CSV), "
            "or one benchmark: " + ", ".join(bench.BENCHMARKS),
        ),
        size_type,
    )
    return parser


def _preset(args):
    """The Preset the arguments name, with everything but its parameters checked (one line each)."""
    import effects

    preset = effects.get(args.preset)  # unknown preset or a broken effect file: one line before anything else
    validate.scalar("--fps", args.fps, low=1.0, high=MAX_FPS)
    validate.seed("--seed", args.seed)
    if args.integrator is not None:
        from fx.integrators import INTEGRATORS

        validate.choice("--integrator", args.integrator, tuple(INTEGRATORS))
    return preset


def _output(args, default: Path) -> Path:
    """Where to write: -o, or the default under out/ (made only when the file is written)."""
    if args.out is not None and not args.out.strip():
        raise ParameterError(f"-o '' is not allowed; give a file name such as {default}")
    return Path(args.out) if args.out else default


def _parameters(args, preset):
    """The preset's validated parameters: defaults <- --params TOML <- --set."""
    from fx import params

    toml = params.load_toml(args.params) if args.params else None
    return preset.parameters(toml=toml, sets=args.sets)


def _effect(args, preset, parameters, tweaks: bool = False):
    """The effect, built (fx.init first: the backend and seed the user chose); tweaks: for re-tuning
    (--watch), see fx.preset.Effect."""
    fx.init(arch=args.arch, seed=args.seed)
    integrator = None
    if args.integrator is not None:
        from fx.integrators import INTEGRATORS

        integrator = INTEGRATORS[args.integrator]()
    return preset.build_from(parameters, seed=args.seed, fps=args.fps, integrator=integrator, tweaks=tweaks)


def _render(args) -> int:
    from render import writers
    from render.animate import check_memory

    preset = _preset(args)
    still = args.frame is not None
    count = args.frame if still else (preset.frames if args.frames is None else args.frames)
    flag = "--frame" if still else "--frames"
    if not (0 if still else 1) <= count <= MAX_FRAMES:
        raise ParameterError(f"{flag} {count} is out of range; use {0 if still else 1} to {MAX_FRAMES}")
    parameters = _parameters(args, preset)
    out = _output(args, OUT / (f"{preset.name}-frame{count}.png" if still else f"{preset.name}.gif"))
    if still and Path(out).suffix.lower() != ".png" and not Path(out).is_dir():  # before what other formats need
        raise ParameterError(f"--frame writes one PNG still; -o {str(out)!r} is not a .png path")
    writers.check_output(out, create_folder=args.out is None, size=None if still else args.size)
    check_memory(max(count, 1), args.size)

    def draw(effect):
        return _draw(args, effect, out, count, still)

    if args.watch:
        from fx import watch

        return watch.run(
            args.preset,
            args.params,
            preset,
            parameters,
            lambda p, v: _effect(args, p, v, tweaks=True),
            lambda p: _parameters(args, p),
            draw,
        )
    start = time.perf_counter()
    effect = _effect(args, preset, parameters)
    built = time.perf_counter() - start
    files, timings = draw(effect)
    timings.update(build=built, total=time.perf_counter() - start)
    _report_render(args, files, count, still, effect.scene, timings)
    return 0


def _draw(args, effect, out: Path, count: int, still: bool):
    """Simulate and draw the effect from where it is, and write the file: (files, timings)."""
    from render import writers
    from render.animate import render_frames

    view = effect.view
    if still:
        images, timings = _still(effect.scene, view, count, args.size)
    else:
        images, timings = render_frames(effect.scene, view, count, args.size, f"rendering {out.name}")
    encoding = time.perf_counter()
    out.parent.mkdir(exist_ok=True)
    files = writers.write(out, images, args.fps)
    timings["encode"] = time.perf_counter() - encoding
    return files, timings


def _still(scene, view, frame: int, size):
    """The state after `frame` frames as one image: ((1, H, W, 3) u8, timings)."""
    from render.renderer import renderer_for

    start = time.perf_counter()
    for _ in range(frame):
        scene.advance()
    middle = time.perf_counter()
    image = renderer_for(*size).render(scene, view)
    return image[None], {"simulate": middle - start, "render": time.perf_counter() - middle}


def _report_render(args, files, count: int, still: bool, scene, timings: dict) -> None:
    where = str(files[0]) if len(files) == 1 else f"{files[0]} ... {files[-1].name} ({len(files)} files)"
    what = f"frame {count}" if still else f"{count} frames"
    print(f"wrote {where}: {what}, {args.size[0]}x{args.size[1]}, {args.fps:g} fps")
    if scene.dropped:
        print(f"fx: note: {scene.dropped} particles were not spawned because a pool was full", file=sys.stderr)
    if args.verbose:
        other = timings["total"] - sum(timings[k] for k in ("build", "simulate", "render", "encode"))
        print(
            f"build {timings['build']:.2f} s, simulate {timings['simulate']:.2f} s, render {timings['render']:.2f} s, "
            f"encode {timings['encode']:.2f} s, other {other:.2f} s, total {timings['total']:.2f} s "
            f"(after start-up)"
        )


def _snapshot(args) -> int:
    from fx import snapshot

    preset = _preset(args)
    if not 0 <= args.frame <= MAX_FRAMES:
        raise ParameterError(f"--frame {args.frame} is out of range; use 0 to {MAX_FRAMES}")
    parameters = _parameters(args, preset)
    out = _output(args, OUT / f"{preset.name}-frame{args.frame}.npz")
    snapshot.check_output(out, create_folder=args.out is None)
    scene = _effect(args, preset, parameters).scene
    for _ in range(args.frame):
        scene.advance()
    snap = scene.snapshot()
    out.parent.mkdir(exist_ok=True)
    fx.save(snap, out)
    counts = ", ".join(f"{name} {int(pool.columns['alive'].astype(bool).sum())}" for name, pool in snap.pools.items())
    print(f"wrote {out}: {preset.name} at frame {args.frame} (t = {scene.time:.4g} s), particles: {counts}")
    return 0


def _diff(args) -> int:
    report = fx.compare(
        args.a,
        args.b,
        atol=validate.scalar("--atol", args.atol, low=0.0),
        rtol=validate.scalar("--rtol", args.rtol, low=0.0),
    )
    print(report)
    return 0 if report.equal else 1


def _show(args) -> int:
    import effects
    from fx import params

    preset = effects.get(args.preset)
    lines = [f"{preset.name}: {preset.summary}"]
    table = [("name", "default", "unit", "range", "help")] + [
        (name, str(default), unit, span, help) for name, default, unit, span, help in params.rows(preset.params)
    ]
    widths = [max(len(row[k]) for row in table) for k in range(4)]
    lines += ["  ".join(cell.ljust(widths[k]) for k, cell in enumerate(row[:4])) + "  " + row[4] for row in table]
    print("\n".join(line.rstrip() for line in lines))
    return 0


def _list(args) -> int:
    import effects

    for name in effects.names():
        print(f"{name:<12} {effects.get(name).summary}")
    return 0


def _sweep(args) -> int:
    from fx import sweep

    return sweep.main(args)


def _studio(args) -> int:
    from fx import studio

    return studio.main(args)


def _bench(args) -> int:
    from fx import bench

    return bench.main(args)


COMMANDS = {
    "list": _list,
    "show": _show,
    "render": _render,
    "snapshot": _snapshot,
    "diff": _diff,
    "sweep": _sweep,
    "bench": _bench,
    "studio": _studio,
}


def run(argv=None, program: bool | None = None) -> None:
    """The `fx` command: main(), then SystemExit with its status. program: this is the process's own
    program (default: the `fx` script or `python -m fx` is), so the process may end without the
    interpreter's teardown (fx.quick_exit); a program that calls run() and goes on keeps its own exit."""
    from fx import quick_exit

    try:
        code = main(argv)
    except BrokenPipeError:  # the reader of the output went away (`fx list | head -1`): no traceback
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # nothing more can reach it
        code = 1
    if _is_the_program() if program is None else program:
        quick_exit.arm(code)
    raise SystemExit(code)


def _is_the_program() -> bool:
    """Whether the process was started as `fx` (its console script) or `python -m fx`."""
    spec = getattr(sys.modules.get("__main__"), "__spec__", None)
    return Path(sys.argv[0]).name == "fx" or (spec is not None and spec.name == "fx.__main__")


def main(argv=None) -> int:
    args = parser().parse_args(argv)
    try:
        with interrupts.sigterm_raises():
            return COMMANDS[args.command](args)
    except FxError as error:
        print(f"fx: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("fx: interrupted; nothing was written", file=sys.stderr)
        return interrupts.EXIT_INTERRUPTED
    except interrupts.Terminated:
        print("fx: terminated; nothing was written", file=sys.stderr)
        return interrupts.EXIT_TERMINATED
