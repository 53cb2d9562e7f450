"""What `fx bench latency` runs in a fresh process, one JSON line on stdout (command() gives the argv):

    first-frame PRESET SPAWNED_AT [--threads N]
    retune PRESET FRAMES REPEATS [--threads N]

first-frame: the time to a preset's first frame, by phase, as wall-clock marks (time.time(), the
parent's clock too): the interpreter's start (from SPAWNED_AT, when the parent started the
process, to its first line: BOOT, which reads the clock before anything imports fx), `import fx`
with render and the presets, fx.init, the build, the kernels' materialisation, and the first frame
(one step and one 512 x 384 render).
Taichi compiles a kernel when it is first called, inside the build and the first frame, so the
two are split by doing them again: a re-tune to the same values is a fresh build that compiles
nothing, and the frame after it is the frame's own cost; materialisation is what the first pair
took beyond the second. Its kernel count is fx.runtime's, with the part of it Taichi spent turning
Python into IR (to_ir), which it does even when the offline cache holds the compiled kernel.

retune: the first build plus FRAMES simulated and rendered frames (what a user waits for after
the process has started), then REPEATS re-tunes, each a value-only change of the preset (see
CHANGES; it alternates with the default so every re-tune changes something) and a new seed,
each followed by the same frames; with the kernels compiled meanwhile.
"""

import argparse
import json
import sys
import time

# Run with `python -c BOOT ARGS`: `python -m fx.bench.latency_probe` would import fx before the first mark.
BOOT = (
    "import time; started = time.time(); import fx, render, effects; imported = time.time(); "
    "from fx.bench import latency_probe; latency_probe.main(started=started, imported=imported)"
)

SIZE = (512, 384)
# A value-only tweak per preset (a rate, a speed or a colour): no layout parameter, so no rebuild.
CHANGES = {
    "confetti": {"cannon.speed": 11.0},
    "dust": {"flow.speed": 0.2},
    "fireworks": {"burst.palette": "gold"},
    "hair": {"head.sway_frequency": 0.6},
    "rain": {"wind.speed": -2.0},
}


def _frame(effect, renderer) -> None:
    effect.scene.advance()
    renderer.render(effect.scene, effect.view)  # returns host pixels: the kernels have finished


def _build(name: str):
    """(the preset's effect, its view built, the renderer), as fx render makes them."""
    import effects
    import render

    effect = effects.build(name, seed=0)
    effect.view  # noqa: B018  (the view is built on first use)
    return effect, render.renderer_for(*SIZE)


def command(*args) -> list[str]:
    """The argv of a probe run: this interpreter, BOOT, the arguments (as strings)."""
    return [sys.executable, "-c", BOOT, *map(str, args)]


def first_frame(name: str, spawned_at: float, threads, started: float, imported: float) -> dict:
    """The phases of the time to the first frame, in seconds (see the module docstring)."""
    import fx

    fx.init(threads=threads)
    initialised = time.time()
    before = fx.runtime.kernels_compiled()
    effect, renderer = _build(name)  # in fx render's order: Taichi's cache keys count the field trees before
    _frame(effect, renderer)
    first = time.time()
    kernels, to_ir = fx.runtime.kernels_compiled() - before, fx.runtime.compile_seconds()
    effect.retune({}, seed=0)  # the same build again, compiling nothing
    effect.view  # noqa: B018  (the view is built on first use)
    rebuilt = time.time()
    _frame(effect, renderer)
    again = time.time()
    build, frame = rebuilt - first, again - rebuilt
    return dict(
        preset=name,
        python_s=started - spawned_at,
        import_s=imported - started,
        init_s=initialised - imported,
        build_s=build,
        materialise_s=max(0.0, (first - initialised) - (build + frame)),
        first_frame_s=frame,
        kernels=kernels,
        to_ir_s=to_ir,
        finished_at=again,
    )


def retune(name: str, frames: int, repeats: int, threads) -> dict:
    """The first build and frames against re-tunes and the same frames (seconds, kernels)."""
    import fx

    fx.init(threads=threads)
    start = time.perf_counter()
    effect, renderer = _build(name)
    for _ in range(frames):
        _frame(effect, renderer)
    first = time.perf_counter() - start
    change, defaults = CHANGES[name], fx.params.as_flat_dict(effect.params)
    default = {key: defaults[key] for key in change}
    before = fx.runtime.kernels_compiled()
    seconds, retunes = [], []
    for k in range(repeats):
        start = time.perf_counter()
        report = effect.retune(change if k % 2 == 0 else default, seed=k + 1)
        for _ in range(frames):
            _frame(effect, renderer)
        seconds.append(time.perf_counter() - start)
        retunes.append(report.seconds)
        if report.layout:
            raise SystemExit(f"{name}: {change} is a layout change ({report})")
    return dict(
        preset=name,
        frames=frames,
        first_s=first,
        retune_s=seconds,
        retune_only_s=retunes,
        kernels=fx.runtime.kernels_compiled() - before,
        change=", ".join(f"{k}={v!r}" for k, v in change.items()),
    )


def main(argv=None, started=None, imported=None) -> None:
    """Run one probe from its arguments (default sys.argv[1:]) and print its JSON line."""
    now = time.time()
    started, imported = started or now, imported or now
    parser = argparse.ArgumentParser(prog="fx.bench.latency_probe")
    parts = parser.add_subparsers(dest="part", required=True)
    first = parts.add_parser("first-frame")
    first.add_argument("preset")
    first.add_argument("spawned_at", type=float)
    tune = parts.add_parser("retune")
    tune.add_argument("preset")
    tune.add_argument("frames", type=int)
    tune.add_argument("repeats", type=int)
    for part in (first, tune):
        part.add_argument("--threads", type=int, default=None)
    args = parser.parse_args(argv)
    if args.part == "first-frame":
        row = first_frame(args.preset, args.spawned_at, args.threads, started, imported)
    else:
        row = retune(args.preset, args.frames, args.repeats, args.threads)
    print(json.dumps(row), flush=True)
