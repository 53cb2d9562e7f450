"""The benchmark harness, one command: `fx bench` (or `python -m fx.bench`, the same) writes the
speed-vs-error report; `fx bench step|integrators|render|encode|host|latency|sweep|studio|strands|hair|plots` runs one
single-purpose part.

The modules, bottom up: timing (the clock), baselines (what the engine is measured against),
problems (the reference problems), tables (the CSV files), then speed, accuracy, presets,
integrators, encode, latency (with latency_probe, what it runs in fresh processes), sweep (with
sweep_variants) and plots, then summaries, report_text and report. The options are declared here and parsed by
fx.cli, so both spellings share its one-line errors; a part is imported only when it runs (but
for the option lists).
"""

import argparse

from fx.errors import ParameterError

BENCHMARKS = (
    "step",
    "integrators",
    "render",
    "encode",
    "host",
    "latency",
    "sweep",
    "studio",
    "strands",
    "hair",
    "plots",
)
REPORT_OPTIONS = (
    ("report_out", "-o"),
    ("report_quick", "--quick"),
    ("report_arch", "--arch"),
    ("report_threads", "--threads"),
)


def count(text: str) -> int:
    """An argparse type: an integer >= 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer; use an integer >= 1") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} is not allowed; use an integer >= 1")
    return value


def preset_names(text: str) -> list[str]:
    """An argparse type: comma-separated preset names, each one of fx's own."""
    import difflib

    import effects

    names = [name.strip() for name in text.split(",")]
    for name in names:
        if name not in effects.names():
            close = difflib.get_close_matches(name, effects.names(), n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            raise argparse.ArgumentTypeError(
                f"--presets: {name!r} is not a preset{hint}; use names from {', '.join(effects.names())}"
            )
    return names


def _threads(parser) -> None:
    parser.add_argument("--threads", type=count, default=None, metavar="N", help="CPU worker threads (default: fx's)")


def add_arguments(parser, size_type) -> None:
    """The options of `fx bench`: the report's, then one subcommand per single-purpose benchmark
    (size_type: the CLI's WIDTHxHEIGHT parser)."""
    parser.usage = (
        "%(prog)s [-o FOLDER] [--quick] [--arch {cpu,gpu}] [--threads N]\n"
        "       %(prog)s {" + ",".join(BENCHMARKS) + "} [options]"
    )
    parser.add_argument(
        "-o", "--out", dest="report_out", metavar="FOLDER", help="report: output folder (default out/bench)"
    )
    parser.add_argument(
        "--quick", dest="report_quick", action="store_true", help="report: a smaller, faster run (about a minute)"
    )
    parser.add_argument(
        "--arch", dest="report_arch", choices=("cpu", "gpu"), help="report: Taichi backend (default cpu)"
    )
    parser.add_argument("--threads", dest="report_threads", type=count, metavar="N", help="report: CPU worker threads")
    commands = parser.add_subparsers(
        dest="benchmark",
        metavar="BENCHMARK",
        parser_class=type(parser),
        help="run one part instead of the whole report",
    )
    step = commands.add_parser("step", help="the engine's step against a hand-written kernel and NumPy")
    step.add_argument("--particles", type=count, default=1_000_000)
    step.add_argument("--steps", type=count, default=20)
    step.add_argument("--repeats", type=count, default=15)
    _threads(step)
    integrators = commands.add_parser("integrators", help="particle-steps/s per integrator; strand speed against error")
    integrators.add_argument("--particles", type=count, default=1_000_000)
    integrators.add_argument("--steps", type=count, default=10)
    integrators.add_argument("--repeats", type=count, default=7)
    _threads(integrators)
    rendering = commands.add_parser("render", help="splats, streaks, strands and a full frame against NumPy")
    rendering.add_argument("--repeats", type=count, default=7)
    _threads(rendering)
    from fx.bench import encode, hair, host, latency, looks, strand_accuracy, strands, studio, sweep

    encode.add_arguments(
        commands.add_parser("encode", help="ms per frame of every writer; the GIF palette against Pillow's; bloom"),
        count,
        preset_names,
    )
    host.add_arguments(
        commands.add_parser("host", help="per preset, a frame's kernels against its host work (target <= 2 ms)"),
        count,
        preset_names,
    )
    latency.add_arguments(
        commands.add_parser(
            "latency", help="time to the first frame, cold and warm; fx render against the floor; re-tune"
        ),
        count,
        preset_names,
    )
    sweep.add_arguments(
        commands.add_parser(
            "sweep", help="a variant's cost on a warm worker; an 8-variant fx sweep on local workers or in turn"
        ),
        size_type,
        count,
    )
    studio.add_arguments(
        commands.add_parser(
            "studio", help="the studio's first preview frame and whole loop after a change, in headless Chromium"
        ),
        count,
        preset_names,
    )
    strand_parser = commands.add_parser("strands", help="the follow-the-leader strand solver against a plain kernel")
    strands.add_arguments(strand_parser, count)
    strand_accuracy.add_arguments(strand_parser, count)  # --compare: springs and ftl against a reference
    hair.add_arguments(
        commands.add_parser("hair", help="a frame of the hair preset's groom, pass by pass"), count, size_type
    )
    looks.add_arguments(
        commands.add_parser("looks", help="what each look feature of a preset costs in its frame time"),
        count,
        size_type,
        preset_names,
    )
    plots = commands.add_parser("plots", help="redraw the report's figures from the CSVs in FOLDER")
    plots.add_argument("folder", metavar="FOLDER", help="the report's data folder, e.g. out/bench/cpu")


def main(args) -> int:
    """`fx bench` from parsed arguments; bad input raises FxError (fx.cli: one line, exit code 2)."""
    if args.benchmark is None:
        return _report(args)
    given = [option for dest, option in REPORT_OPTIONS if getattr(args, dest) not in (None, False)]
    if given:
        raise ParameterError(
            f"{', '.join(given)} before {args.benchmark!r} belongs to the report; "
            f"write the options of `fx bench {args.benchmark}` after its name"
        )
    parts = {"step": _step, "integrators": _integrators, "render": _render, "encode": _encode}
    parts.update(host=_host, latency=_latency, sweep=_sweep, studio=_studio, strands=_strands, hair=_hair, looks=_looks)
    return {**parts, "plots": _plots}[args.benchmark](args)


def _report(args) -> int:
    from fx.bench import report

    report.run(args.report_out, quick=args.report_quick, arch=args.report_arch or "cpu", threads=args.report_threads)
    return 0


def _step(args) -> int:
    import fx
    from fx.bench import speed

    fx.init(threads=args.threads)
    print("\n".join(speed.step_table(args.particles, args.steps, args.repeats)))
    return 0


def _integrators(args) -> int:
    import fx
    from fx.bench import integrators, speed

    fx.init(threads=args.threads)
    print(speed.versions())
    print("\n".join(integrators.free_particles(args.particles, args.steps, args.repeats)))
    print()
    print("\n".join(integrators.strands()))
    return 0


def _render(args) -> int:
    import fx
    from fx.bench import speed

    fx.init(threads=args.threads)
    print("\n".join(speed.render_table(speed.render_throughput(args.repeats, extras=True))))
    return 0


def _encode(args) -> int:
    from fx.bench import encode

    return encode.run(args)


def _host(args) -> int:
    from fx.bench import host

    return host.run(args)


def _latency(args) -> int:
    from fx.bench import latency

    return latency.run(args)


def _sweep(args) -> int:
    from fx.bench import sweep

    return sweep.run(args)


def _studio(args) -> int:
    from fx.bench import studio

    return studio.run(args)


def _strands(args) -> int:
    if args.compare:
        from fx.bench import strand_accuracy

        return strand_accuracy.run(args)
    from fx.bench import strands

    return strands.run(args)


def _hair(args) -> int:
    from fx.bench import hair

    return hair.run(args)


def _looks(args) -> int:
    from fx.bench import looks

    return looks.run(args)


def _plots(args) -> int:
    from pathlib import Path

    from fx.bench import plots

    for path in plots.redraw(Path(args.folder)):
        print(path)
    return 0
