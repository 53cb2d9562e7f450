"""Sweep speed: an 8-variant sweep on a local Dask cluster against the same 8 renders one after another.

    .venv/bin/python -m fx.sweep.bench [--repeats 3] [--workers 2] [--frames 120] [--size 512x384] [--gif]

Both sides are the same `fx sweep` command in a fresh process, with --no-cache so every variant is
rendered: `--workers 0` runs the 8 jobs one after another in that process (one Taichi runtime with
a thread per core, compiling each variant's kernels in turn); `--workers N` starts a LocalCluster of
N single-threaded worker processes. The wall time is the whole command, start-up included, because
that is what a user waits for. Runs alternate (sequential, parallel, sequential, ...) so a change in
the machine's load falls on both sides; the medians and their ratio are printed.
"""

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SWEEP = ["fireworks", "--set", "burst.count=100,200,400,800", "--seeds", "0-1"]


def _time(args, out: Path) -> float:
    start = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "fx", "sweep", *SWEEP, *args, "--no-cache", "-o", str(out)],
                          capture_output=True, text=True)
    seconds = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"fx sweep failed ({done.returncode}): {done.stderr.strip()}")
    return seconds


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m fx.sweep.bench", description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--frames", type=int, default=120)
    parser.add_argument("--size", default="512x384")
    parser.add_argument("--gif", action="store_true", help="render every frame (the animated sheet) too")
    args = parser.parse_args(argv)
    common = ["--frames", str(args.frames), "--size", args.size] + (["--gif"] if args.gif else [])
    sequential, parallel = [], []
    with tempfile.TemporaryDirectory() as folder:
        for k in range(args.repeats):
            sequential.append(_time([*common, "--workers", "0"], Path(folder) / "sequential.png"))
            parallel.append(_time([*common, "--workers", str(args.workers)], Path(folder) / "parallel.png"))
            print(f"run {k + 1}: one after another {sequential[-1]:.1f} s, {args.workers} workers "
                  f"{parallel[-1]:.1f} s (load average {os.getloadavg()[0]:.1f})", flush=True)
    seq, par = statistics.median(sequential), statistics.median(parallel)
    mode = "animated" if args.gif else "stills"
    print(f"8 variants (fireworks {' '.join(SWEEP[1:])}, {args.frames} frames, {args.size}, {mode}), median of "
          f"{args.repeats}: one after another {seq:.1f} s, {args.workers} local workers {par:.1f} s, "
          f"speed-up {seq / par:.2f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
