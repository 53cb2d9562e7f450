"""The `fx` command line. Bad input gets one line on stderr and exit code 2, never a traceback."""

from __future__ import annotations

import argparse
import sys

import fx
from fx.errors import FxError


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="fx", description="Headless particle-effects simulator.")
    parser.add_argument("--version", action="version", version=f"fx {fx.__version__}")
    commands = parser.add_subparsers(dest="command", metavar="COMMAND")
    commands.required = True
    commands.add_parser("list", help="list the effect presets, one per line")
    bench = commands.add_parser("bench", help="time the engine's step against a hand kernel and NumPy")
    bench.add_argument("--particles", type=int, default=1_000_000, help="particle count (default 1e6)")
    bench.add_argument("--repeats", type=int, default=15, help="timed runs per variant (default 15)")
    return parser


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.command == "list":
            import effects

            for name in effects.names():
                print(name)
            return 0
        if args.command == "bench":
            from fx import bench

            return bench.main(["step", "--particles", str(args.particles), "--repeats", str(args.repeats)])
    except FxError as error:
        print(f"fx: error: {error}", file=sys.stderr)
        return 2
    return 0
