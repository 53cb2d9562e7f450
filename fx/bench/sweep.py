"""Sweep speed: an 8-variant sweep on a local Dask cluster against the same 8 renders one after another.

    .venv/bin/python -m fx.sweep.bench [--repeats 3] [--workers 2] [--frames 120] [--size 512x384] [--gif]

Both sides are the same `fx sweep` command in a fresh process, with --no-cache so every variant is
rendered: `--workers 0` runs the 8 jobs one after another in that process (one Taichi runtime with
a thread per core, compiling each variant's kernels in turn); `--workers N` starts a LocalCluster of
N single-threaded worker processes. The wall time is the whole command, start-up included, because
that is what a user waits for. Runs alternate (sequential, parallel, sequential, ...) so a change in
the machine's load falls on both sides; the medians and their ratio are printed.

Taichi's offline cache: fx's kernels are compiled for each scene's fields, and the cache key depends
on how many field trees the process made before (a job's place in its process) as well as on the
pool sizes. Re-running the same sequential sweep therefore finds every kernel cached, while the
cluster hands jobs to workers in a different order each time and compiles again: comparing those
would measure the cache, not the engine. So by default (`--taichi-cache cold`) every timed command
gets its own empty cache folder (TI_OFFLINE_CACHE_FILE_PATH), as for a sweep of values never rendered
before; `--taichi-cache shared` uses the user's cache as it is.
"""

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SWEEP = ["fireworks", "--set", "burst.count=100,200,400,800", "--seeds", "0-1"]


def _cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)  # the command and the workers it reaped
    return usage.ru_utime + usage.ru_stime


def _time(args, out: Path, taichi_cache) -> tuple[float, float]:
    """(wall s, CPU s of the whole process tree) of one fx sweep command."""
    env = dict(os.environ)
    if taichi_cache is not None:
        env["TI_OFFLINE_CACHE_FILE_PATH"] = tempfile.mkdtemp(dir=taichi_cache)
    start, cpu = time.perf_counter(), _cpu()
    done = subprocess.run([sys.executable, "-m", "fx", "sweep", *SWEEP, *args, "--no-cache", "-o", str(out)],
                          capture_output=True, text=True, env=env)
    seconds = time.perf_counter() - start
    if done.returncode != 0:
        raise SystemExit(f"fx sweep failed ({done.returncode}): {done.stderr.strip()}")
    return seconds, _cpu() - cpu


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m fx.sweep.bench", description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--frames", type=int, default=120)
    parser.add_argument("--size", default="512x384")
    parser.add_argument("--gif", action="store_true", help="render every frame (the animated sheet) too")
    parser.add_argument("--taichi-cache", choices=("cold", "shared"), default="cold",
                        help="cold: an empty Taichi offline cache for every timed run (default); shared: the user's")
    args = parser.parse_args(argv)
    common = ["--frames", str(args.frames), "--size", args.size] + (["--gif"] if args.gif else [])
    sequential, parallel, cpu_seq, cpu_par = [], [], [], []
    with tempfile.TemporaryDirectory() as folder:
        caches = folder if args.taichi_cache == "cold" else None
        for k in range(args.repeats):
            for walls, cpus, workers, name in ((sequential, cpu_seq, 0, "sequential"),
                                               (parallel, cpu_par, args.workers, "parallel")):
                wall, cpu = _time([*common, "--workers", str(workers)], Path(folder) / f"{name}.png", caches)
                walls.append(wall)
                cpus.append(cpu)
            print(f"run {k + 1}: one after another {sequential[-1]:.1f} s (CPU {cpu_seq[-1]:.1f} s), "
                  f"{args.workers} workers {parallel[-1]:.1f} s (CPU {cpu_par[-1]:.1f} s); "
                  f"load average {os.getloadavg()[0]:.1f}", flush=True)
    seq, par = statistics.median(sequential), statistics.median(parallel)
    mode = "animated" if args.gif else "stills"
    print(f"8 variants (fireworks {' '.join(SWEEP[1:])}, {args.frames} frames, {args.size}, {mode}, "
          f"{args.taichi_cache} Taichi cache), median of "
          f"{args.repeats}: one after another {seq:.1f} s, {args.workers} local workers {par:.1f} s, "
          f"speed-up {seq / par:.2f}x; CPU time {statistics.median(cpu_seq):.1f} s against "
          f"{statistics.median(cpu_par):.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
