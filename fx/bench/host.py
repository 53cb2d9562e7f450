"""`fx bench host`: per preset at its defaults, a frame's wall time split into the kernels' run time
and the host's work (everything else: Python, NumPy, launching), with the launches it made.

The split: Taichi runs a CPU kernel inside its launch call, so the time spent in those calls is the
kernels' (the clock is read around Taichi's own launch of the compiled kernel, after the Python
side has prepared its arguments, which counts as host work). Host work is the calling thread's CPU
time outside those calls (time.thread_time: a busy machine that takes the core away does not count
as work); wall and kernel times are wall-clock. Frames are timed one by one after warm frames (the
first ones compile and fill the pools); medians are printed.
Target: at most HOST_TARGET_MS of host work a frame at every preset's defaults.
"""

import contextlib
import statistics
import time

HOST_TARGET_MS = 2.0


class LaunchClock:
    """Counts Taichi's kernel launches and the seconds spent in them while installed (state).

    Taichi calls `runtime.prog.launch_kernel(...)` for every launch; while installed, prog is a
    stand-in that times that one method and hands every other attribute on (bound once, so the
    stand-in costs nothing after the first use)."""

    def __init__(self, prog):
        object.__setattr__(self, "program", prog)  # Taichi's own, given back on removal
        object.__setattr__(self, "seconds", 0.0)
        object.__setattr__(self, "cpu_seconds", 0.0)  # this thread's CPU time in launches
        object.__setattr__(self, "launches", 0)

    def launch_kernel(self, *args):
        start, cpu = time.perf_counter(), time.thread_time()
        try:
            return self.program.launch_kernel(*args)
        finally:
            object.__setattr__(self, "seconds", self.seconds + time.perf_counter() - start)
            object.__setattr__(self, "cpu_seconds", self.cpu_seconds + time.thread_time() - cpu)
            object.__setattr__(self, "launches", self.launches + 1)

    def __getattr__(self, name):
        value = getattr(self.program, name)
        object.__setattr__(self, name, value)
        return value


@contextlib.contextmanager
def launch_clock():
    """A LaunchClock installed as Taichi's program for the duration."""
    from taichi.lang import impl

    runtime = impl.get_runtime()
    clock = LaunchClock(runtime.prog)
    runtime.prog = clock
    try:
        yield clock
    finally:
        runtime.prog = clock.program


def frame_split(scene, frames: int) -> dict:
    """Medians over `frames` frames of the scene, one at a time: wall, kernels and host ms, launches."""
    import taichi as ti

    walls, kernels, hosts, launches = [], [], [], []
    with launch_clock() as clock:
        for _ in range(frames):
            ti.sync()
            seconds, cpu_in, count = clock.seconds, clock.cpu_seconds, clock.launches
            start, cpu = time.perf_counter(), time.thread_time()
            scene.advance()
            ti.sync()
            walls.append(time.perf_counter() - start)
            kernels.append(clock.seconds - seconds)
            hosts.append(time.thread_time() - cpu - (clock.cpu_seconds - cpu_in))
            launches.append(clock.launches - count)
    return {
        "wall_ms": 1e3 * statistics.median(walls),
        "kernel_ms": 1e3 * statistics.median(kernels),
        "host_ms": 1e3 * statistics.median(hosts),
        "launches": statistics.median(launches),
    }


def rows(names, frames: int = 60, warm: int = 40) -> list[dict]:
    """One row per preset: its frame split at its defaults after `warm` frames."""
    import effects

    out = []
    for name in names:
        effect = effects.build(name, seed=0)
        for _ in range(warm):
            effect.scene.advance()
        out.append({"preset": name, **frame_split(effect.scene, frames)})
    return out


def table(rows_: list[dict]) -> list[str]:
    lines = [f"{'preset':10s} {'wall ms':>8s} {'kernels ms':>11s} {'host ms':>8s} {'launches':>9s}  host target"]
    for row in rows_:
        met = "met" if row["host_ms"] <= HOST_TARGET_MS else "NOT met"
        lines.append(
            f"{row['preset']:10s} {row['wall_ms']:8.2f} {row['kernel_ms']:11.2f} {row['host_ms']:8.2f} "
            f"{row['launches']:9.0f}  <= {HOST_TARGET_MS:g} ms: {met}"
        )
    return lines


def add_arguments(parser, count_type, presets_type) -> None:
    """The options of `fx bench host`."""
    parser.add_argument("--frames", type=count_type, default=60, help="frames timed per preset (default 60)")
    parser.add_argument("--warm", type=count_type, default=40, help="frames run first (default 40)")
    parser.add_argument("--presets", type=presets_type, default=None, metavar="A,B", help="(default: all five)")
    parser.add_argument("--threads", type=count_type, default=None, metavar="N", help="CPU worker threads")


def run(args) -> int:
    import effects
    import fx

    fx.init(threads=args.threads)
    print("\n".join(table(rows(args.presets or effects.names(), args.frames, args.warm))))
    return 0
