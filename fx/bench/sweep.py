"""`fx bench sweep`, two parts (--only picks one):

- variants: what one variant costs on a warm worker, its job against its frames' own work, with
  the job re-tuning the effect of the last (fx.bench.sweep_variants: a value-only sweep, spark.drag,
  and a layout sweep, burst.count).
- parallel: an 8-variant `fx sweep` on a local Dask cluster against the same 8 renders one after
  another, each side the whole command in a fresh process (start-up included: that is what a user
  waits for), with --no-cache so every variant is rendered. Runs alternate between the two sides,
  so a change in the machine's load falls on both; the medians and their ratio are printed. Its
  sweep is over burst.count, a layout parameter (field(layout=True)): every count builds its
  effect (its second seed re-tunes it), so this measures the parallel speed-up of building sweeps.

Taichi's offline cache key depends on how many field trees the process made before a kernel (a
job's place in its process) as well as on the pool sizes: a repeated sequential sweep finds every
kernel cached, while the cluster hands jobs out in a new order each time and compiles again. So by
default (`--taichi-cache cold`) every timed command gets its own empty cache, as for values never
rendered before; `--taichi-cache shared` uses the user's cache as it is.
"""

import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from fx.errors import FxError

SWEEP = ["fireworks", "--set", "burst.count=100,200,400,800", "--seeds", "0-1"]


def add_arguments(parser, size_type, count_type) -> None:
    """The options of `fx bench sweep` (size_type, count_type: the CLI's WIDTHxHEIGHT and >= 1 parsers)."""
    parser.add_argument("--repeats", type=count_type, default=3, help="runs of each side (default 3)")
    parser.add_argument("--workers", type=count_type, default=2, help="local cluster size (default 2)")
    parser.add_argument("--frames", type=count_type, default=120, help="frames per variant (default 120)")
    parser.add_argument(
        "--size", type=size_type, default=(512, 384), help="WIDTHxHEIGHT of each cell (default 512x384)"
    )
    parser.add_argument("--gif", action="store_true", help="render every frame (the animated sheet) too")
    parser.add_argument("--only", choices=("variants", "parallel"), default=None, help="run one part (default: both)")
    parser.add_argument("--threads", type=count_type, default=None, metavar="N", help="variants: CPU worker threads")
    parser.add_argument(
        "--taichi-cache",
        choices=("cold", "shared"),
        default="cold",
        help="cold: an empty Taichi offline cache for every timed run (default); shared: the user's",
    )


def _cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)  # the command and the workers it reaped
    return usage.ru_utime + usage.ru_stime


def _time(args, out: Path, taichi_cache) -> tuple[float, float]:
    """(wall s, CPU s of the whole process tree) of one fx sweep command."""
    env = dict(os.environ)
    if taichi_cache is not None:
        env["TI_OFFLINE_CACHE_FILE_PATH"] = tempfile.mkdtemp(dir=taichi_cache)
    start, cpu = time.perf_counter(), _cpu()
    done = subprocess.run(
        [sys.executable, "-m", "fx", "sweep", *SWEEP, *args, "--no-cache", "-o", str(out)],
        capture_output=True,
        text=True,
        env=env,
    )
    seconds = time.perf_counter() - start
    if done.returncode != 0:
        raise FxError(f"fx sweep failed with exit code {done.returncode}: {done.stderr.strip()}")
    return seconds, _cpu() - cpu


def run(args) -> int:
    """The parts asked for: the variants' costs, then the two sides of the parallel sweep."""
    if args.only in (None, "variants"):
        _variants(args)
    if args.only in (None, "parallel"):
        if args.only is None:
            print()
        _parallel(args)
    return 0


def _variants(args) -> None:
    import fx
    from fx.bench import sweep_variants

    runtime = fx.init(threads=args.threads)
    mode = "animated" if args.gif else "stills"
    print(
        f"per variant on a warm worker ({sweep_variants.PRESET} over seeds 0-1, {args.frames} frames, "
        f"{args.size[0]}x{args.size[1]}, {mode}, {runtime.cpu_threads} threads), median of {args.repeats}, "
        "interleaved (s): the job (re-tuning the last job's effect where only values differ), the job building "
        "its effect, and the frames' own work (simulate + render on an effect built beforehand)",
        flush=True,
    )
    rows = sweep_variants.measure(args.frames, args.repeats, args.size, animated=args.gif)
    print("\n".join(sweep_variants.table(rows)), flush=True)


def _parallel(args) -> None:
    """Time both sides, alternating, printing each run and then the medians."""
    size = f"{args.size[0]}x{args.size[1]}"
    common = ["--frames", str(args.frames), "--size", size] + (["--gif"] if args.gif else [])
    sequential, parallel, cpu_seq, cpu_par = [], [], [], []
    with tempfile.TemporaryDirectory() as folder:
        caches = folder if args.taichi_cache == "cold" else None
        for k in range(args.repeats):
            for walls, cpus, workers, name in (
                (sequential, cpu_seq, 0, "sequential"),
                (parallel, cpu_par, args.workers, "parallel"),
            ):
                wall, cpu = _time([*common, "--workers", str(workers)], Path(folder) / f"{name}.png", caches)
                walls.append(wall)
                cpus.append(cpu)
            print(
                f"run {k + 1}: one after another {sequential[-1]:.1f} s (CPU {cpu_seq[-1]:.1f} s), "
                f"{args.workers} workers {parallel[-1]:.1f} s (CPU {cpu_par[-1]:.1f} s); "
                f"load average {os.getloadavg()[0]:.1f}",
                flush=True,
            )
    seq, par = statistics.median(sequential), statistics.median(parallel)
    mode = "animated" if args.gif else "stills"
    print(
        f"8 variants (fireworks {' '.join(SWEEP[1:])}: each count builds, burst.count sets the layout; "
        f"{args.frames} frames, {size}, {mode}, "
        f"{args.taichi_cache} Taichi cache), median of "
        f"{args.repeats}: one after another {seq:.1f} s, {args.workers} local workers {par:.1f} s, "
        f"speed-up {seq / par:.2f}x; CPU time {statistics.median(cpu_seq):.1f} s against "
        f"{statistics.median(cpu_par):.1f} s"
    )
