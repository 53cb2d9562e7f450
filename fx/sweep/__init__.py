"""`fx sweep`: render a grid of parameter values and seeds, and lay the variants out as a contact sheet.

    from fx import sweep
    report = sweep.run("fireworks", sets=["burst.count=100,200,400", "spark.drag=0.5:2:4"], seeds="0-3",
                       frames=60, size=(192, 144), out="out/fireworks-sweep.png")
    report.failures       # {variant index: one-line error} for the cells that failed

Steps: check every input (grid.py says which errors stop the sweep up front and which fail one
cell), validate each variant against the preset's parameter model, look each up in the cache
(cache.py), run the rest as independent jobs on Dask distributed or in this process (engine.py,
jobs.py; those that share their layout parameters one after another, so that a process re-tunes
its last effect rather than building one), store what came back, and write the sheet PNG (and,
with animate, the sheet GIF) through render/writers.py, atomically. Each cell is the variant's
frame `frame` (default: the last of `frames`), exactly as `render.still(scene, view, frame=frame)`
gives it.
"""

import dataclasses
import os
import sys
import time
from pathlib import Path

from fx import arguments, files, validate
from fx.errors import ParameterError
from fx.progress import bar as progress_bar
from fx.scene import MAX_FPS, MAX_FRAMES
from fx.sweep import cache as caching
from fx.sweep import engine, grid
from fx.sweep.jobs import Job, layout_of

DEFAULT_SIZE = (192, 144)
AUTO = "auto"
MAX_ANIMATION_BYTES = 4 * 2**30  # the animated sheet and its cells' frames, held in memory while it is written


@dataclasses.dataclass
class Report:
    """What a sweep did: the files, the variants with their labels and cache keys (None where the model
    rejected the variant), which keys were rendered now and which came from the cache, the failed
    cells by variant index, where the jobs ran (the engine, and host:pid per rendered key), the sheet's
    layout (render.sheet.Layout: where each cell is), the wall time and the jobs' summed time in seconds."""

    sheet: Path
    animation: Path | None
    variants: list
    labels: list
    keys: list
    rendered: list
    cached: list
    failures: dict
    engine: str
    where: dict
    layout: object
    seconds: float
    job_seconds: float


def _title(preset: str, axes, frame: int, frames: int, size, animate: bool) -> str:
    fixed = [f"{axis.key}={axis.values[0]}" for axis in axes if not axis.varied]
    shown = f"frame {frame} of {frames}" if animate else f"frame {frame}"
    return "  ".join([preset, *fixed, f"{shown}, {size[0]}x{size[1]}"])


def _jobs(plan: "_Plan", variants, mode: str, length: int):
    """Validate each variant against the preset's model: its cache key (None where the model rejects
    it), the failures so far by variant index, and one job per distinct key with the key's inputs."""
    from fx import params

    keys, failures, jobs = [], {}, {}
    preset = plan.preset
    for variant in variants:
        try:
            parameters = preset.parameters(toml=plan.toml, sets=variant.sets)
        except ParameterError as error:  # a value the model rejects fails only its cell
            keys.append(None)
            failures[variant.index] = str(error)
            continue
        key, inputs = caching.key(
            preset, params.as_flat_dict(parameters), variant.seed, mode, length, plan.size, plan.fps
        )
        keys.append(key)
        job = Job(key, plan.spec, variant.sets, variant.seed, plan.fps, plan.size, length, plan.animate, plan.toml)
        jobs.setdefault(key, (job, inputs))
    if len(failures) == len(variants):
        first = failures[0]
        raise ParameterError(first if len(variants) == 1 else f"every variant was rejected; the first: {first}")
    return keys, failures, jobs


def _check_memory(layout, count: int, frames: int) -> None:
    """An animated sheet is assembled in memory: refuse, up front, one that would not fit comfortably."""
    width, height = layout.size
    need = frames * 3 * (width * height + count * layout.cell[0] * layout.cell[1])
    if need > MAX_ANIMATION_BYTES:
        raise ParameterError(
            f"--gif of {count} cells x {frames} frames would need {need / 2**30:.1f} GiB in memory "
            f"(at most {MAX_ANIMATION_BYTES / 2**30:.0f}); use fewer frames, a smaller --size or "
            f"fewer variants"
        )


def _cache_folder(folder):
    """The cache folder, created; OutputError now, before any work, if it cannot be written."""
    from fx.errors import OutputError

    if folder is None:
        return None
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise OutputError(
            f"cache folder {str(folder)!r} cannot be made ({error.strerror}); use --cache DIR or --no-cache"
        ) from None
    if not os.access(folder, os.W_OK):
        raise OutputError(f"cache folder {str(folder)!r} is not writable; use --cache DIR or --no-cache")
    return folder


@dataclasses.dataclass(frozen=True)
class _Plan:
    """A sweep's inputs, checked (parameters): the preset and how to find it again on a worker
    (spec: its name, or its effect file's absolute path), frames, the frame shown, fps, cell size,
    seeds, base TOML tree, whether to animate, the sheet's path and the animation's."""

    preset: object
    spec: str
    frames: int
    frame: int
    fps: float
    size: tuple
    seeds: tuple
    toml: dict | None
    animate: bool
    out: Path
    animation: Path | None


def _plan(preset, frames, frame, animate, size, fps, seeds, toml, out) -> _Plan:
    """Every input checked before any work (ParameterError or OutputError, one line each)."""
    import effects
    from render import writers

    found = effects.get(preset)  # unknown preset or a broken effect file: one line before anything else
    spec = str(Path(preset).resolve()) if effects.is_file(preset) else preset
    frames = validate.integer("--frames", found.frames if frames is None else frames, low=1, high=MAX_FRAMES)
    frame = frames if frame is None else frame
    if isinstance(frame, bool) or not isinstance(frame, int) or not 1 <= frame <= frames:
        raise ParameterError(f"--frame {frame!r} is out of range; use 1 to --frames ({frames})")
    fps = validate.scalar("--fps", fps, low=1.0, high=MAX_FPS)
    size = tuple(validate.integer("--size", side, low=16, high=4096) for side in size)
    seeds = (seeds,) if isinstance(seeds, int) else seeds
    seeds = grid.parse_seeds(seeds) if isinstance(seeds, str) else tuple(validate.seed("--seeds", s) for s in seeds)
    if not seeds:
        raise ParameterError("--seeds is empty; give at least one seed, e.g. 0 or 0-3")
    defaulted = out is None
    out = files.OUT / f"{found.name}-sweep.png" if defaulted else Path(out)
    files.check_not_folder(out, f"{found.name}-sweep.png")  # before the extension, as fx render's -o
    if out.suffix.lower() != ".png":
        raise ParameterError(
            f"-o {str(out)!r} is not allowed; the sheet is a .png (with --gif, a .gif is written beside it)"
        )
    writers.check_output(out, create_folder=defaulted)
    return _Plan(
        found, spec, frames, frame, fps, size, seeds, toml, animate, out, out.with_suffix(".gif") if animate else None
    )


def run(
    preset: str,
    sets=(),
    *,
    seeds="0",
    frames=None,
    frame=None,
    animate=False,
    size=DEFAULT_SIZE,
    fps=30.0,
    toml=None,
    out=None,
    cache_dir=AUTO,
    workers=None,
    cluster=None,
    note=None,
) -> Report:
    """Run a sweep and write its sheet; see the module docstring. preset: a name or an effect
    file's path. seeds: "0-3"-style text or ints. cache_dir: a folder, None for no cache, or
    "auto" for .sweep-cache beside the sheet. note(str): where notes go (default: a line on stderr)."""
    from render import sheet

    started = time.perf_counter()
    say = note or (lambda line: print(f"fx: note: {line}", file=sys.stderr))
    plan = _plan(preset, frames, frame, animate, size, fps, seeds, toml, out)
    engine.check(workers, cluster)
    axes, variants = grid.product(plan.preset.params, sets, plan.seeds)
    names = grid.short_names([axis.key for axis in axes if axis.varied])
    labels = [grid.label(variant, names, len(plan.seeds) > 1) for variant in variants]
    title = _title(plan.preset.name, axes, plan.frame, plan.frames, plan.size, animate)
    lengths = [len(plan.seeds)] + [len(axis.values) for axis in reversed(axes)]
    layout = sheet.Layout.fit(len(variants), sheet.columns_for(len(variants), lengths), plan.size, labels, title)
    if animate:
        _check_memory(layout, len(variants), plan.frames)
    mode, length = ("animation", plan.frames) if animate else ("still", plan.frame)
    keys, failures, jobs = _jobs(plan, variants, mode, length)
    store = caching.Cache(_cache_folder(plan.out.parent / ".sweep-cache" if cache_dir == AUTO else cache_dir))
    frames_by_key, cached = _cached(store, jobs, animate)
    todo = [job for key, (job, _) in jobs.items() if key not in frames_by_key]
    # those of one layout one after another, so that a process re-tunes its last effect (jobs.warm_effect)
    todo.sort(key=lambda job: layout_of(plan.preset, jobs[job.key][1]["parameters"]))
    how = engine.plan(len(todo), workers, cluster)
    if how.note:
        say(how.note)
    shown = (plan.frame - 1) if animate else 0
    rendered, errors, where, job_seconds = _render(how, todo, jobs, store, frames_by_key, shown, animate)
    failures.update({variant.index: errors[key] for variant, key in zip(variants, keys) if key in errors})
    good = {v.index: frames_by_key[k] for v, k in zip(variants, keys) if k in frames_by_key}
    _write_sheets(plan, layout, sheet.base(layout, labels, title, failures), good, shown)
    return Report(
        plan.out,
        plan.animation,
        variants,
        labels,
        keys,
        rendered,
        cached,
        dict(sorted(failures.items())),
        how.describe(),
        where,
        layout,
        time.perf_counter() - started,
        job_seconds,
    )


def _cached(store, jobs: dict, animate: bool):
    """The cells the cache already holds: {key: frames}, and their keys in order."""
    frames_by_key, cached = {}, []
    for key in jobs:
        hit = store.get(key, animate)
        if hit is not None:
            frames_by_key[key] = hit
            cached.append(key)
    return frames_by_key, cached


def _render(how, todo, jobs: dict, store, frames_by_key: dict, shown: int, animate: bool):
    """Run the jobs, keeping and caching each result as it comes: (rendered keys, {key: error},
    {key: where it ran}, the jobs' summed seconds)."""
    errors, rendered, where, seconds = {}, [], {}, [0.0]
    bar = progress_bar(len(todo), "rendering variants") if todo else None

    def on_result(result):
        seconds[0] += result.seconds
        where[result.key] = result.where
        if result.error is None:
            frames_by_key[result.key] = result.frames
            rendered.append(result.key)
            meta = dict(
                jobs[result.key][1], seconds=round(result.seconds, 3), cpu=round(result.cpu, 3), where=result.where
            )
            store.put(result.key, result.frames, shown, animate, meta)
        else:
            errors[result.key] = result.error
        if bar is not None:
            bar.advance(bar.task_ids[0])

    try:
        engine.run(how, todo, on_result)
    finally:
        if bar is not None:
            bar.stop()
    return rendered, errors, where, seconds[0]


def _write_sheets(plan: _Plan, layout, background, good: dict, shown: int) -> None:
    """The sheet PNG (the folder made now if it was the default), and the animated sheet with --gif."""
    import numpy as np

    from render import sheet, writers

    plan.out.parent.mkdir(exist_ok=True)
    writers.write(plan.out, sheet.compose(background, layout, {i: f[shown] for i, f in good.items()})[None], plan.fps)
    if plan.animation is not None:
        movie = np.stack(
            [sheet.compose(background, layout, {i: f[k] for i, f in good.items()}) for k in range(plan.frames)]
        )
        writers.write(plan.animation, movie, plan.fps)


def add_arguments(parser, size_type) -> None:
    """The `fx sweep` options (size_type: the CLI's WIDTHxHEIGHT parser)."""
    parser.add_argument("preset", help="a preset (fx list) or the path of your own effect file (.py)")
    parser.add_argument(
        "--set",
        dest="sets",
        action="append",
        default=[],
        metavar="KEY=VALUES",
        help="values to sweep (repeatable): a list a,b,c, a range lo:hi:n (n values, ends "
        "included) or one value, e.g. --set burst.count=100,200,400 --set spark.drag=0.5:2:4",
    )
    parser.add_argument("--seeds", default="0", help="seeds: 0-3, 0,5,9 or 0-2,7 (default 0)")
    parser.add_argument("--params", metavar="FILE.toml", help="base parameters from a TOML file (before --set)")
    parser.add_argument("--frames", type=arguments.whole, help="frames to simulate (default: the preset's)")
    parser.add_argument(
        "--frame", type=arguments.whole, help="the frame each cell shows, 1 to --frames (default: the last)"
    )
    parser.add_argument(
        "--gif", action="store_true", help="also render every frame and write an animated sheet (.gif beside the .png)"
    )
    parser.add_argument(
        "--size", type=size_type, default=DEFAULT_SIZE, help="WIDTHxHEIGHT of each cell (default 192x144)"
    )
    parser.add_argument("--fps", type=arguments.number, default=30.0, help="frames per second (default 30)")
    parser.add_argument(
        "--workers",
        type=arguments.whole,
        help="local cluster size (default: one per core; 0: run the jobs one after another in this process)",
    )
    parser.add_argument(
        "--cluster", metavar="ADDRESS", help="send the jobs to an existing Dask scheduler, e.g. tcp://HOST:8786"
    )
    parser.add_argument("--cache", metavar="DIR", help="cache folder (default: .sweep-cache beside the sheet)")
    parser.add_argument("--no-cache", action="store_true", help="render every variant, store nothing")
    parser.add_argument("-o", "--out", help="the sheet .png (default out/PRESET-sweep.png)")


def main(args) -> int:
    """`fx sweep` from parsed arguments: 0 when every cell rendered, 1 when some failed (the sheet
    shows them); up-front errors raise FxError (the CLI prints one line, exit 2)."""
    from fx import params

    if args.out is not None and not args.out.strip():
        raise ParameterError("-o '' is not allowed; give a file name such as out/fireworks-sweep.png")
    if args.no_cache and args.cache:
        raise ParameterError("--cache and --no-cache are both given; choose one")
    toml = params.load_toml(args.params) if args.params else None
    report = run(
        args.preset,
        args.sets,
        seeds=args.seeds,
        frames=args.frames,
        frame=args.frame,
        animate=args.gif,
        size=args.size,
        fps=args.fps,
        toml=toml,
        out=args.out,
        cache_dir=None if args.no_cache else (args.cache or AUTO),
        workers=args.workers,
        cluster=args.cluster,
    )
    width, height = args.size
    layout = f"{len(report.variants)} variant{'s' if len(report.variants) != 1 else ''}, cells of {width}x{height}"
    extra = f" and {report.animation}" if report.animation else ""
    print(f"wrote {report.sheet}{extra}: {layout}")
    parts = []
    if report.rendered or not report.cached:
        parts.append(f"rendered {len(report.rendered)} on {report.engine}")
    if report.cached:
        parts.append(f"{len(report.cached)} from the cache")
    print(f"{', '.join(parts)}; {report.seconds:.1f} s in all")
    for index, message in report.failures.items():
        print(f"fx: variant {index + 1} ({report.labels[index]}) failed: {message}", file=sys.stderr)
    if report.failures:
        print(
            f"fx: {len(report.failures)} of {len(report.variants)} variants failed; the others are on the sheet",
            file=sys.stderr,
        )
        return 1
    return 0
