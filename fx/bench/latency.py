"""`fx bench latency` and the report's latency section: how long a user waits for a picture, per preset.

Every figure comes from fresh processes (fx.bench.latency_probe, or the `fx render` command), so each
pays what a user's command pays; the parts take turns within each repeat, presets in an order
rotated every repeat, so a burst of load hits them alike; figures are medians over the repeats.

- First frame: the phases from the process's start to its first frame (see latency_probe), with a
  cold Taichi offline cache (an empty folder of its own, through TI_OFFLINE_CACHE_FILE_PATH) and
  warm (the same folder, the next run).
- End to end: the wall time of `fx render PRESET -o FILE.gif --verbose` at its defaults (the
  preset's frames, 512 x 384 GIF), split as it prints it (build, simulate, render, encode) plus
  start-up (the rest: the interpreter, imports, fx.init and the exit), beside the floor: the wall
  time of `python -c "import fx; fx.init()"` in the same repeat. Both use one offline cache folder
  of the benchmark's, filled by an untimed round first: what a user sees from the second run on.
  That round also leaves Python's bytecode of fx's modules, as a first run does by default, even
  where PYTHONDONTWRITEBYTECODE is set (without it every run compiles them again, 0.1-0.25 s
  measured, which a user's second run does not pay).
- Re-tune: in one process, the first build plus the preset's frames (simulated and rendered, not
  encoded) against a value-only re-tune with a new seed plus the same frames, with the kernels
  compiled during the re-tunes and their frames.

The targets are judged on rows alone (targets(): the report and the tests feed it rows).
"""

import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from fx.errors import FxError

FULL = dict(repeats=3, frames=None, retunes=2)  # frames None: each preset's own
QUICK = dict(repeats=1, frames=10, retunes=2)
TARGET_FIREWORKS_FLOOR, TARGET_EVERY_FLOOR, TARGET_RETUNE_RATIO = 4.0, 5.0, 0.25
# Presets whose defaults draw far more than the others judged against their own bound: hair's
# 20,000 shaded, self-shadowed strands (its frames cost what they draw).
TARGET_PRESET_FLOOR = {"hair": 12.0}
FIRST_PARTS = ("python", "import", "init", "build", "materialise", "first_frame")
RENDER_PARTS = ("startup", "build", "simulate", "render", "encode")
_VERBOSE = re.compile(
    r"build (?P<build>[\d.]+) s, simulate (?P<simulate>[\d.]+) s, render (?P<render>[\d.]+) s, "
    r"encode (?P<encode>[\d.]+) s, other (?P<other>[\d.]+) s, total (?P<total>[\d.]+) s"
)


def add_arguments(parser, count_type, presets_type) -> None:
    """The options of `fx bench latency` (count_type: the CLI's >= 1 parser; presets_type: names)."""
    parser.add_argument("--repeats", type=count_type, default=FULL["repeats"], help="runs of each part (default 3)")
    parser.add_argument(
        "--frames", type=count_type, default=None, help="frames of the render and re-tune parts (default: the preset's)"
    )
    parser.add_argument("--presets", type=presets_type, default=None, metavar="A,B", help="(default: all five)")
    parser.add_argument("--threads", type=count_type, default=None, metavar="N", help="CPU worker threads")


# ------------------------------------------------------------------ one fresh process each


def _run(argv: list[str], cache: Path, what: str, bytecode: bool = False) -> tuple[str, float]:
    """(stdout, wall seconds) of a command run with `cache` as Taichi's offline cache (bytecode:
    letting Python write the bytecode of what it imports, whatever PYTHONDONTWRITEBYTECODE says)."""
    env = dict(os.environ, TI_OFFLINE_CACHE_FILE_PATH=str(cache))
    if bytecode:
        env.pop("PYTHONDONTWRITEBYTECODE", None)
    start = time.perf_counter()
    done = subprocess.run(argv, capture_output=True, text=True, env=env)
    seconds = time.perf_counter() - start
    if done.returncode != 0:
        last = (done.stderr.strip().splitlines() or ["(no output)"])[-1]
        raise FxError(f"{what} failed with exit code {done.returncode}: {last}")
    return done.stdout, seconds


def first_frame(name: str, cache: Path, threads, which: str) -> dict:
    """One time-to-first-frame row (seconds per phase, kernels compiled), `which` "cold" or "warm"."""
    from fx.bench import latency_probe

    spawned = time.time()
    options = ["--threads", threads] if threads else []
    out, wall = _run(latency_probe.command("first-frame", name, spawned, *options), cache, f"{name}'s first frame")
    row = json.loads(out.strip().splitlines()[-1])
    row["exit_s"] = (spawned + wall) - row.pop("finished_at")
    row["total_s"] = sum(row[f"{part}_s"] for part in FIRST_PARTS)
    return dict(row, cache=which)


def _floor_command(threads) -> list[str]:
    return [sys.executable, "-c", f"import fx; fx.init(threads={threads!r})"]


def _render_command(name: str, frames, out: Path, threads) -> list[str]:
    """`fx render NAME --verbose -o OUT` (with --threads: the same CLI with fx.init's threads set)."""
    arguments = ["render", name, "--verbose", "-o", str(out)] + (["--frames", str(frames)] if frames else [])
    if threads is None:
        return [sys.executable, "-m", "fx", *arguments]
    pinned = (
        "import functools, sys, fx; from fx import cli; "
        f"fx.init = functools.partial(fx.init, threads={threads}); cli.run(sys.argv[1:], program=True)"
    )
    return [sys.executable, "-c", pinned, *arguments]


def end_to_end(name: str, frames, cache: Path, folder: Path, threads, warming: bool = False) -> dict:
    """One end-to-end row: the floor's wall time, then `fx render`'s and its printed split (warming:
    the untimed round, which also writes Python's bytecode)."""
    _, floor = _run(_floor_command(threads), cache, "the floor (import fx; fx.init())", warming)
    command = _render_command(name, frames, folder / f"{name}.gif", threads)
    out, wall = _run(command, cache, f"fx render {name}", warming)
    match = _VERBOSE.search(out)
    if match is None:
        raise FxError(f"fx render {name} --verbose printed no time split: {out.strip()!r}")
    split = {k: float(v) for k, v in match.groupdict().items()}
    frames_done = int(re.search(r": (\d+) frames", out).group(1))
    return dict(
        preset=name,
        frames=frames_done,
        floor_s=floor,
        wall_s=wall,
        startup_s=wall - sum(split[part] for part in ("build", "simulate", "render", "encode")),
        **{f"{part}_s": split[part] for part in ("build", "simulate", "render", "encode")},
    )


def retune(name: str, frames, retunes: int, cache: Path, threads) -> dict:
    """One re-tune row: the first build and frames, the median re-tune and frames, kernels compiled."""
    import effects
    from fx.bench import latency_probe

    frames = frames or effects.get(name).frames
    options = ["--threads", threads] if threads else []
    out, _ = _run(latency_probe.command("retune", name, frames, retunes, *options), cache, f"{name}'s re-tune")
    row = json.loads(out.strip().splitlines()[-1])
    row["retune_s"] = statistics.median(row["retune_s"])
    row["retune_only_s"] = statistics.median(row["retune_only_s"])
    return row


def measure(names, repeats: int, frames=None, retunes: int = 2, threads=None, log=None) -> dict:
    """Every part for every preset: {"first": rows, "render": rows, "retune": rows} (one row per run)."""
    rows = {"first": [], "render": [], "retune": []}
    with tempfile.TemporaryDirectory() as tmp:
        folder, shared = Path(tmp), Path(tmp) / "taichi-cache"
        for name in names:  # the untimed round: the shared cache holds every kernel of fx render
            if log:
                log(f"  latency: warming the offline cache with {name}")
            end_to_end(name, frames, shared, folder, threads, warming=True)
        for repeat in range(repeats):
            shift = repeat % len(names)
            for name in names[shift:] + names[:shift]:
                if log:
                    log(f"  latency: {name}, run {repeat + 1} of {repeats}")
                cold = Path(tempfile.mkdtemp(dir=tmp, prefix="cold-"))
                rows["first"] += [first_frame(name, cold, threads, which) for which in ("cold", "warm")]
                rows["render"].append(end_to_end(name, frames, shared, folder, threads))
                rows["retune"].append(retune(name, frames, retunes, shared, threads))
    return rows


# ------------------------------------------------------------------ summaries, from rows alone


def _median(rows, key):
    return statistics.median(r[key] for r in rows)


def _by_preset(rows) -> dict:
    out = {}
    for r in rows:
        out.setdefault(r["preset"], []).append(r)
    return out


def first_summary(rows) -> list[dict]:
    """Per preset and cache state: the median of every phase, the kernels, the phase that bounds it."""
    out = []
    for name, runs in _by_preset(rows).items():
        for which in ("cold", "warm"):
            these = [r for r in runs if r["cache"] == which]
            if not these:
                continue
            parts = {part: _median(these, f"{part}_s") for part in FIRST_PARTS}
            out.append(
                dict(
                    preset=name,
                    cache=which,
                    **parts,
                    total=_median(these, "total_s"),
                    exit=_median(these, "exit_s"),
                    to_ir=_median(these, "to_ir_s"),
                    kernels=max(r["kernels"] for r in these),
                    bound=max(parts, key=parts.get),
                    runs=len(these),
                )
            )
    return out


def render_summary(rows) -> list[dict]:
    """Per preset: the medians of the wall time, the floor and every part; their ratio; the largest part."""
    out = []
    for name, runs in _by_preset(rows).items():
        parts = {part: _median(runs, f"{part}_s") for part in RENDER_PARTS}
        wall, floor = _median(runs, "wall_s"), _median(runs, "floor_s")
        out.append(
            dict(
                preset=name,
                frames=runs[0]["frames"],
                wall=wall,
                floor=floor,
                ratio=wall / floor,
                **parts,
                bound=max(parts, key=parts.get),
                runs=len(runs),
            )
        )
    return out


def retune_summary(rows) -> list[dict]:
    """Per preset: the medians of the first build + frames and of a re-tune + frames, their ratio, kernels."""
    out = []
    for name, runs in _by_preset(rows).items():
        first, again = _median(runs, "first_s"), _median(runs, "retune_s")
        out.append(
            dict(
                preset=name,
                change=runs[0]["change"],
                frames=runs[0]["frames"],
                first=first,
                retune=again,
                retune_only=_median(runs, "retune_only_s"),
                ratio=again / first,
                kernels=max(r["kernels"] for r in runs),
                runs=len(runs),
            )
        )
    return out


def targets(render_rows, retune_rows, defaults: bool = True) -> list[list]:
    """[target, measured, verdict] of the latency targets, from the summaries' rows; `defaults`: the
    renders were at every preset's own frame count (else each verdict says it is not the defaults')."""
    ratios = {r["preset"]: r["ratio"] for r in render_rows}
    bound = {name: TARGET_PRESET_FLOOR.get(name, TARGET_EVERY_FLOOR) for name in ratios}
    worst = max(ratios, key=lambda name: ratios[name] / bound[name])  # the nearest its own bound
    own = "".join(f", {name} {bound[name]:g}x" for name in sorted(ratios) if bound[name] != TARGET_EVERY_FLOOR)
    slowest = max(retune_rows, key=lambda r: r["ratio"])
    kernels = {r["preset"]: r["kernels"] for r in retune_rows}
    compiled = [name for name, k in kernels.items() if k]
    caveat = "" if defaults else " (fewer frames than the defaults; the full report judges this)"
    rows = []
    if "fireworks" in ratios:
        rows.append(
            [
                f"`fx render fireworks` <= {TARGET_FIREWORKS_FLOOR:g}x the floor (`import fx; fx.init()`)",
                f"{ratios['fireworks']:.1f}x",
                _verdict(ratios["fireworks"] <= TARGET_FIREWORKS_FLOOR) + caveat,
            ]
        )
    rows += [
        [
            f"`fx render PRESET` <= {TARGET_EVERY_FLOOR:g}x the floor, every preset{own}",
            f"{ratios[worst]:.1f}x at the most against its bound ({worst}, {bound[worst]:g}x)",
            _verdict(all(ratios[name] <= bound[name] for name in ratios)) + caveat,
        ],
        [
            f"re-tune + re-render <= {TARGET_RETUNE_RATIO} of the first build + render, every preset",
            f"{slowest['ratio']:.2f} at the most ({slowest['preset']})",
            _verdict(slowest["ratio"] <= TARGET_RETUNE_RATIO) + caveat,
        ],
        [
            "re-tune + re-render compiles no kernel, every preset",
            f"{', '.join(f'{n} {k}' for n, k in kernels.items() if k)} compiled" if compiled else "0 on every preset",
            _verdict(not compiled),
        ],
    ]
    return rows


def _verdict(ok) -> str:
    return "met" if ok else "NOT met"


# ------------------------------------------------------------------ printing


def table(rows: dict, defaults: bool = True) -> list[str]:
    """`fx bench latency`'s printed tables and targets, from measure()'s rows."""
    lines = ["Time to the first frame (s): fresh process, Taichi offline cache cold (empty) and warm (the next run)"]
    lines.append("(materialise: the kernels' compilation or loading, to IR its Python-to-IR part; exit: after it)")
    head = ["preset", "cache"] + list(FIRST_PARTS) + ["total", "kernels", "to IR", "exit", "bound by"]
    lines.append(" ".join(f"{h:>11}" if k > 1 else f"{h:<10}" for k, h in enumerate(head)))
    for r in first_summary(rows["first"]):
        cells = [f"{r[p]:11.3f}" for p in FIRST_PARTS] + [f"{r['total']:11.2f}", f"{r['kernels']:11d}"]
        cells += [f"{r['to_ir']:11.3f}", f"{r['exit']:11.3f}", f"{r['bound']:>11}"]
        lines.append(f"{r['preset']:<10} {r['cache']:<10} " + " ".join(cells))
    lines += ["", "End to end, `fx render PRESET` (s), beside the floor `python -c 'import fx; fx.init()'`"]
    head = ["preset", "frames"] + list(RENDER_PARTS) + ["wall", "floor", "x floor", "bound by"]
    lines.append(" ".join(f"{h:>9}" if k else f"{h:<10}" for k, h in enumerate(head)))
    for r in render_summary(rows["render"]):
        cells = [f"{r['frames']:9d}"] + [f"{r[p]:9.2f}" for p in RENDER_PARTS]
        cells += [f"{r['wall']:9.2f}", f"{r['floor']:9.2f}", f"{r['ratio']:8.1f}x", f"{r['bound']:>9}"]
        lines.append(f"{r['preset']:<10} " + " ".join(cells))
    lines += ["", "Re-tune (a value-only change, a new seed) + re-render in the same process (s)"]
    lines.append(
        f"{'preset':<10} {'change':<26} {'frames':>6} {'first build+frames':>18} {'re-tune+frames':>15} "
        f"{'re-tune':>8} {'ratio':>6} {'kernels':>7}"
    )
    for r in retune_summary(rows["retune"]):
        lines.append(
            f"{r['preset']:<10} {r['change']:<26} {r['frames']:6d} {r['first']:18.2f} {r['retune']:15.2f} "
            f"{r['retune_only']:8.3f} {r['ratio']:6.2f} {r['kernels']:7d}"
        )
    lines += ["", "Targets:"]
    for target, measured, verdict in targets(render_summary(rows["render"]), retune_summary(rows["retune"]), defaults):
        lines.append(f"  {target}: {measured}: {verdict}")
    return lines


def run(args) -> int:
    """`fx bench latency` from parsed arguments."""
    import platform

    import taichi as ti

    import effects

    names = args.presets or effects.names()
    print(
        f"latency benchmark: {', '.join(names)}; median of {args.repeats} fresh processes per part, interleaved; "
        f"threads {args.threads or 'fx default'}, taichi {'.'.join(map(str, ti.__version__))}, "
        f"python {platform.python_version()}",
        flush=True,
    )
    rows = measure(names, args.repeats, args.frames, FULL["retunes"], args.threads, log=_log)
    print()
    print("\n".join(table(rows, defaults=args.frames is None)))
    return 0


def _log(text: str) -> None:
    print(text, file=sys.stderr, flush=True)
