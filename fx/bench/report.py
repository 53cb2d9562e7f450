"""The speed-vs-error report: `fx bench [-o out/bench] [--quick] [--arch cpu|gpu]`.

One command regenerates everything: the float64 accuracy half runs in a subprocess
(fx.bench_accuracy: convergence, work-precision, stability), the speed half here in float32, the
engine's default (fx.bench_speed: throughput against N with a bandwidth bound, render throughput;
fx.bench_presets: the per-preset integrator choice and ms per frame), then the figures
(fx.bench_plots, from the CSVs alone) and report.md. Output: OUT/report.md (OUT/report-gpu.md for
--arch gpu) and OUT/ARCH/ with the CSVs, JSON metadata and PNGs, so GPU figures sit beside the CPU
ones. numerics.md section 3 is the specification.
"""

import json
import math
import os
import platform
import statistics
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import fx
from fx.bench import accuracy as bench_accuracy
from fx.bench import plots as bench_plots
from fx.bench import presets as bench_presets
from fx.bench import problems as bench_problems
from fx.bench import speed as bench_speed
from fx.errors import OutputError, ParameterError

FLOOR_RELATIVE = 1e-10  # errors below this x the problem's scale are float64 rounding, not truncation
ORDER_SLACK = 0.1
TARGET_NUMPY_RATIO, TARGET_BOUND_FRACTION = 5.0, 0.7


def _log(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def machine(runtime) -> dict:
    import taichi as ti

    try:
        import matplotlib

        mpl = matplotlib.__version__
    except ImportError:
        mpl = None
    return dict(machine=f"{_cpu_model()}, {os.cpu_count()} logical cores", platform=platform.platform(),
                arch=runtime.arch, backend=runtime.backend, threads=runtime.cpu_threads,
                python=platform.python_version(), taichi=".".join(map(str, ti.__version__)), numpy=np.__version__,
                matplotlib=mpl, fx=fx.__version__)


def output_dirs(out, arch: str) -> tuple[Path, Path]:
    """(OUT, OUT/ARCH), checked before any work: OUT's parent must exist; OUT is created."""
    if out is None or not str(out).strip():
        raise ParameterError("-o '' is not allowed; give a folder such as out/bench")
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise OutputError(f"-o {str(out)!r} is a file; give a folder such as out/bench")
    if not out.parent.is_dir():
        raise OutputError(f"the folder {str(out.parent)!r} does not exist; create it or choose another -o")
    if not os.access(out.parent, os.W_OK):
        raise OutputError(f"the folder {str(out.parent)!r} is not writable; choose another -o")
    return out, out / arch


# ------------------------------------------------------------------ summaries (pure: rows in, facts out)


def order_table(rows: list[dict], scales: dict) -> list[dict]:
    """Per problem and integrator: theory, the local orders, the measured (asymptotic) order and
    whether it is within ORDER_SLACK of the theory."""
    out = []
    for key in dict.fromkeys((r["problem"], r["integrator"]) for r in rows):
        mine = sorted((r for r in rows if (r["problem"], r["integrator"]) == key), key=lambda r: r["substeps"])
        substeps, errors = [r["substeps"] for r in mine], [float(r["error"]) for r in mine]
        theory = float(mine[0]["order_theory"])
        floor = FLOOR_RELATIVE * scales[key[0]]
        measured = bench_problems.measured_order(substeps, errors, floor)
        out.append(dict(problem=key[0], integrator=key[1], theory=theory,
                        local=bench_problems.local_orders(substeps, errors), measured=measured,
                        smallest_error=min(errors), largest_error=max(e for e in errors if math.isfinite(e))
                        if any(math.isfinite(e) for e in errors) else math.inf,
                        within=(math.isfinite(theory) and math.isfinite(measured)
                                and abs(measured - theory) <= ORDER_SLACK)))
    return out


def equal_error(rows: list[dict], problem: str, target: float) -> dict:
    """Per integrator, the wall time per frame and force evaluations at error `target`
    (log-log interpolation between the sweep's points; absent if it never gets there)."""
    out = {}
    for name in dict.fromkeys(r["integrator"] for r in rows if r["problem"] == problem):
        pts = sorted((r for r in rows if r["problem"] == problem and r["integrator"] == name
                      and math.isfinite(float(r["error"])) and float(r["error"]) > 0 and r.get("frame_ms") not in ("", None)),
                     key=lambda r: -float(r["error"]))
        errors = [float(r["error"]) for r in pts]
        if len(pts) < 2 or not min(errors) <= target <= max(errors):
            continue
        le = -np.log([float(r["error"]) for r in pts])
        t = np.interp(-math.log(target), le, np.log([float(r["frame_ms"]) for r in pts]))
        w = np.interp(-math.log(target), le, np.log([float(r["evaluations"]) for r in pts]))
        out[name] = dict(frame_ms=float(np.exp(t)), evaluations=float(np.exp(w)))
    return out


def stability_summary(axes: list[dict], cells: list[dict]) -> tuple[list[dict], dict]:
    rows = []
    for key in dict.fromkeys((r["family"], r["integrator"]) for r in axes):
        mine = [r for r in axes if (r["family"], r["integrator"]) == key]
        measured = [float(r["measured"]) for r in mine]
        theory = float(mine[0]["theory"])
        finite = [m for m in measured if math.isfinite(m)]
        med = statistics.median(finite) if finite else math.inf
        rel = (med / theory - 1) if math.isfinite(theory) and theory > 0 and math.isfinite(med) else None
        rows.append(dict(family=key[0], integrator=key[1], theory=theory, measured=med, spread=(min(measured), max(measured)),
                         relative=rel, grid_top=mine[0]["grid_top"], steps=mine[0]["steps"]))
    agree = {}
    for key in dict.fromkeys((r["integrator"], r["fps"]) for r in cells):
        mine = [r for r in cells if (r["integrator"], r["fps"]) == key]
        agree[key] = (sum(int(r["measured_stable"]) == int(r["theory_stable"]) for r in mine), len(mine))
    return rows, agree


# ------------------------------------------------------------------ the run


def run(out=None, quick: bool = False, arch: str = "cpu", threads=None) -> Path:
    """Run every section and write the report; returns the report's path."""
    started = time.perf_counter()
    out, folder = output_dirs(out if out is not None else "out/bench", arch)
    runtime = fx.init(arch=arch, threads=threads)
    if arch == "gpu" and runtime.backend in ("x64", "arm64"):
        raise ParameterError("--arch gpu found no CUDA, Vulkan or Metal device on this machine; use --arch cpu")
    folder.mkdir(parents=True, exist_ok=True)
    meta = machine(runtime)
    meta["quick"] = quick

    _log(f"fx bench: accuracy (float64 subprocess) -> {folder}")
    command = [sys.executable, "-m", "fx.bench.accuracy", str(folder.resolve()), "--arch", arch]
    if quick:
        command.append("--quick")
    if threads:
        command += ["--threads", str(threads)]
    t0 = time.perf_counter()
    done = subprocess.run(command, cwd=Path(__file__).resolve().parents[2])
    if done.returncode != 0:
        raise fx.FxError(f"the accuracy subprocess failed with exit code {done.returncode} (command: {' '.join(command)})")
    meta["accuracy_seconds"] = time.perf_counter() - t0

    repeats = 5
    _log("fx bench: step throughput and the memory-bandwidth bound (float32)")
    sizes = (1_000, 10_000, 100_000, 1_000_000) if quick else (1_000, 10_000, 100_000, 1_000_000, 10_000_000)
    t0 = time.perf_counter()
    # the steps are noisy on a shared machine: more and longer runs in the full report
    rows = bench_speed.throughput(sizes, repeats if quick else 11, _log, particle_steps=5e6 if quick else 2e7)
    bench_accuracy.write_csv(folder / "throughput.csv", rows)
    speed_meta = speed_summary(rows)
    (folder / "speed_meta.json").write_text(json.dumps(speed_meta, indent=1))

    meta["throughput_seconds"] = time.perf_counter() - t0
    _log("fx bench: render throughput")
    t0 = time.perf_counter()
    render_rows = bench_speed.render_throughput(repeats, n=100_000 if quick else 1_000_000)
    bench_accuracy.write_csv(folder / "render.csv", render_rows)

    meta["render_seconds"] = time.perf_counter() - t0
    _log("fx bench: per preset: ms per frame")
    t0 = time.perf_counter()
    import effects
    import render

    renderer = render.Renderer(512, 384)
    frame_rows = [bench_presets.frame_split(name, frames=5 if quick else 20, warm=3 if quick else 40, renderer=renderer)
                  for name in effects.names()]
    bench_accuracy.write_csv(folder / "presets_frames.csv", frame_rows)

    meta["frames_seconds"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    choice_rows, choices = [], {}
    if not quick:
        _log("fx bench: per preset: cheapest integrator meeting the tolerance")
        for name in effects.names():
            search = bench_presets.PresetAccuracy(name)
            best, evaluated = bench_presets.choose(search, log=_log)
            default = bench_presets.default_choice(search)
            choices[name] = dict(best=best, default=default, tolerance=search.tolerance,
                                 reference_substeps=search.reference_substeps,
                                 reference_error=search.reference_error(), horizon=search.horizon)
            choice_rows += evaluated
        bench_accuracy.write_csv(folder / "presets_choice.csv", choice_rows)

    meta["choice_seconds"] = time.perf_counter() - t0
    figures = []
    try:
        figures = bench_plots.make_all(folder)
    except ImportError:
        _log("fx bench: matplotlib is missing: no figures (pip install -e '.[bench]')")
    meta["seconds"] = time.perf_counter() - started
    (folder / "meta.json").write_text(json.dumps(meta, indent=1, default=str))
    report = out / ("report.md" if arch == "cpu" else f"report-{arch}.md")
    text = write_report(folder, report, meta, speed_meta, choices, [f.name for f in figures])
    tmp = report.with_name(report.name + ".tmp")
    tmp.write_text(text)
    tmp.replace(report)
    _log(f"fx bench: wrote {report} and {folder}/ in {meta['seconds']:.0f} s")
    return report


# ------------------------------------------------------------------ report.md


def _fmt(x, digits=3) -> str:
    if x is None or x == "":
        return "-"
    x = float(x)
    if math.isinf(x):
        return "inf"
    if math.isnan(x):
        return "-"
    return f"{x:.{digits}g}"


def _table(header, rows) -> list[str]:
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)] + \
           ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]


def speed_summary(rows: list[dict], n: int = 1_000_000) -> dict:
    """The bound at the target's N (or the largest N below it): the copies measured there."""
    n = max(r["n"] for r in rows if r["n"] <= n)
    row = next(r for r in rows if r["n"] == n and r["variant"] == "engine")
    return {key: row[key] for key in ("n", "bound_rate", "bytes_per_particle_step", "copy_taichi", "copy_numpy")}


def write_report(folder: Path, report: Path, meta: dict, speed: dict, choices: dict, figures: list) -> str:
    rel = os.path.relpath(folder, report.parent)
    acc = json.loads((folder / "accuracy_meta.json").read_text())
    conv = bench_plots.read_csv(folder / "convergence.csv")
    scales = {p["name"]: p["scale"] for p in acc["problems"]}
    orders = order_table(conv, scales)
    axes, agree = stability_summary(bench_plots.read_csv(folder / "stability_axes.csv"),
                                    bench_plots.read_csv(folder / "stability_map.csv"))
    through = bench_plots.read_csv(folder / "throughput.csv")
    render_rows = bench_plots.read_csv(folder / "render.csv")
    frames = bench_plots.read_csv(folder / "presets_frames.csv")

    def fig(name, alt):
        return [f"![{alt}]({rel}/{name})", ""] if name in figures else [f"({name}: not drawn, matplotlib missing)", ""]

    def row(n, variant):
        return next(x for x in through if x["n"] == n and x["variant"] == variant)

    n6 = speed["n"]
    at = {r["variant"]: r for r in through if r["n"] == n6}
    largest = max(r["n"] for r in through)
    last = row(largest, "engine")
    numpy_ratio = at["numpy"]["ms_per_step"] / at["engine"]["ms_per_step"]
    bound_fraction = at["engine"]["rate"] / speed["bound_rate"]
    taichi_bound = speed["copy_taichi"] / speed["bytes_per_particle_step"]
    hand_fraction = at["hand kernel"]["rate"] / speed["bound_rate"]
    near = {r["variant"]: r for r in render_rows if r["case"].startswith("points, nearest")}
    splat_ratio = near["numpy"]["ms"] / near["engine"]["ms"]
    smooth = [o for o in orders if o["problem"] != "contact" and math.isfinite(o["theory"])]
    orders_ok = sum(o["within"] for o in smooth)

    def verdict(ok):
        return "met" if ok else "NOT met"

    lines = [f"# fx speed against error ({meta['arch']}{', quick' if meta['quick'] else ''})", "",
             f"Machine: {meta['machine']}; {meta['platform']}. Backend {meta['backend']}, threads {meta['threads']}. "
             f"Accuracy sections in float64 ({acc['backend']}), speed sections in float32 (the default). "
             f"python {meta['python']}, taichi {meta['taichi']}, numpy {meta['numpy']}, matplotlib {meta['matplotlib']}, "
             f"fx {meta['fx']}. Took {meta['seconds']:.0f} s (accuracy subprocess {meta['accuracy_seconds']:.0f} s). "
             "Timings exclude JIT compilation (an untimed first call), call ti.sync() before every clock read, and "
             f"are medians of {acc['repeats']} or more runs with min..max spread. The machine may be shared: read "
             "ratios measured in one run rather than absolute times.", "",
             "Regenerate everything: `fx bench -o out/bench` (add `--quick` for a smoke run, `--arch gpu` on a GPU "
             f"machine); redraw the figures from the CSVs: `python -m fx.bench_plots {folder}`. Raw data: "
             f"`{rel}/*.csv`.", "",
             "## Targets", ""]
    lines += _table(["target", "measured", ""], [
        [f"engine step >= {TARGET_NUMPY_RATIO:g}x NumPy at {n6:,} particles", f"{numpy_ratio:.1f}x",
         verdict(numpy_ratio >= TARGET_NUMPY_RATIO)],
        [f"engine step >= {TARGET_BOUND_FRACTION} of the memory-bandwidth bound at {n6:,}",
         f"{bound_fraction:.2f} of the best copy's bandwidth ({at['engine']['rate'] / taichi_bound:.2f} of a Taichi "
         f"copy kernel's; the hand-written kernel: {hand_fraction:.2f})"
         + (f"; at {largest:,} ({bench_speed.particle_bytes() * largest / 1e6:.0f} MB of particles): "
            f"{last['rate'] / last['bound_rate']:.2f}" if largest != n6 else ""),
         verdict(bound_fraction >= TARGET_BOUND_FRACTION)],
        ["nearest-pixel splatting >= the NumPy baseline (projection + splat on both sides)",
         f"{splat_ratio:.2f}x NumPy's speed", verdict(splat_ratio >= 1.0)],
        [f"measured convergence orders within {ORDER_SLACK} of theory (smooth problems)",
         f"{orders_ok} of {len(smooth)}", verdict(orders_ok == len(smooth))
         + (" (--quick: two or three step sizes; the full report judges this)" if meta["quick"] else "")],
    ])
    lines += ["", "## 1. Problems", ""]
    lines += _table(["problem", "parameters", "reference", "error measure"],
                    [[p["title"], p["parameters"], p["reference"], p["measure"]] for p in acc["problems"]])
    lines += ["", f"The strand's reference (numpy float64 RK4 at {acc['strand_reference_substeps']} substeps per "
                  f"frame) differs from the one at half its step by {_fmt(acc['strand_reference_check'])} m. "
                  f"The contact reference's first-bounce restitution: {acc['contact_restitution']:.4f} "
                  f"(textbook exp(-zeta pi / sqrt(1 - zeta^2)) = {math.exp(-0.1 * math.pi / math.sqrt(0.99)):.4f}). "
                  f"Every problem runs {acc['copies']} identical copies in one simulation, so wall time measures "
                  "particle work and not only kernel launches; errors are copy 0's.", ""]
    lines += ["## 2. Convergence", ""] + fig("convergence.png", "convergence")
    lines += ["Local orders log2(e(h) / e(h/2)) from the coarsest halving to the finest; 'measured' is the finest "
              f"one whose error is above the float64 floor ({FLOOR_RELATIVE:g} x the problem's scale).", ""]
    lines += _table(["problem", "integrator", "theory", "measured", "local orders", "errors (m)", ""],
                    [[o["problem"], o["integrator"], "exact" if math.isinf(o["theory"]) else _fmt(o["theory"]),
                      _fmt(o["measured"]), " ".join(_fmt(x, 3) for x in o["local"]),
                      f"{_fmt(o['largest_error'])} .. {_fmt(o['smallest_error'])}",
                      ("ok" if o["within"] else "off") if math.isfinite(o["theory"]) else "at rounding"]
                     for o in orders])
    lines += ["", "Contact converges at first order for every method (the dashpot switches on when the ball touches "
              "the floor, so the force jumps inside a step) and unevenly: where the touch-down falls within a step "
              "changes from one step size to the next. Exponential is exact for the spark: its errors are rounding "
              "(and the 1e-12 truncation of its small-z series).", ""]
    lines += ["## 3. Work-precision", ""] + fig("work_precision.png", "work precision")
    speed_rows = []
    for p in acc["problems"]:
        done = 0
        for k in range(1, -16, -1):  # decades of error, the largest first; two per problem
            target = 10.0**k
            costs = equal_error(conv, p["name"], target)
            if len(costs) < 2 or done == 2:
                continue
            done += 1
            fastest = min(costs, key=lambda k: costs[k]["frame_ms"])
            others = ", ".join(f"{k} {costs[k]['frame_ms'] / costs[fastest]['frame_ms']:.1f}x "
                               f"({costs[k]['evaluations'] / costs[fastest]['evaluations']:.1f}x evals)"
                               for k in costs if k != fastest)
            speed_rows.append([p["name"], _fmt(target), fastest, f"{costs[fastest]['frame_ms']:.3g} ms/frame",
                               others or "-"])
    lines += ["Speed-up at equal error (interpolated on the sweep; x = how much slower each other integrator that "
              "reaches the error is than the fastest, in wall time and in force evaluations):", ""]
    lines += _table(["problem", "error (m)", "fastest", "its cost", "the others: slower by"], speed_rows) + [""]
    lines += ["## 4. Stability", ""] + fig("stability.png", "stability") + fig("stability_map.png", "stability map")
    lines += [f"Measured: the largest step at which a bank of linear systems stays bounded for {axes[0]['steps']} "
              "steps (their largest amplitude in the second half within 2x of that in the first, and within 100x "
              "of the start), on a grid of rates 1.2 % apart, at several steps h; theory from fx.stability "
              "(|R(h lambda)| <= 1; symplectic Euler h^2 w^2 + 2 h g <= 4).", ""]
    lines += _table(["test problem", "integrator", "theory h*rate", "measured (median over h)", "spread", "difference"],
                    [[r["family"], r["integrator"], "none" if r["theory"] == 0 else _fmt(r["theory"], 4),
                      _fmt(r["measured"], 4) if math.isfinite(r["measured"]) else f"> {r['grid_top']:g} (all stable)",
                      f"{_fmt(r['spread'][0], 4)}..{_fmt(r['spread'][1], 4)}",
                      f"{100 * r['relative']:+.1f} %" if r["relative"] is not None else
                      ("finite-horizon artefact" if r["theory"] == 0 else "-")] for r in axes])
    lines += ["", "Damped oscillators on the (stiffness, damping) map: measured stability agrees with the theory in "
              + ", ".join(f"{name} at {fps} fps {a}/{n} cells" for (name, fps), (a, n) in agree.items())
              + " (the rest sit on the boundary, where growth of a fraction of a percent per step does not show in "
              "300 steps).", ""]
    lines += ["## 5. Throughput", ""] + fig("throughput.png", "throughput")
    lines += [f"Memory-bandwidth bound: {speed['bytes_per_particle_step']} bytes per particle-step (read alive, "
              "pos, vel, 1/m, age, life; write pos, vel, age) over the better of two copies of a large buffer, "
              "measured at every N in the same interleaved repeats as the steps: NumPy's copy (libc memcpy, one "
              "core) and a Taichi kernel copying 16-byte vectors on every core, read + write counted. At "
              f"{speed['n']:,}: NumPy {speed['copy_numpy'] / 1e9:.1f} GB/s, Taichi {speed['copy_taichi'] / 1e9:.1f} "
              f"GB/s, so {speed['bound_rate']:.3g} particle-steps/s. The step touches {bench_speed.particle_bytes()} bytes of each "
              f"particle (1e6: {bench_speed.particle_bytes()} MB), which stay in cache from one step to the next where they fit, while the copies move "
              f"2 x {bench_speed.COPY_MEGABYTES} MB: a fraction above 1 means the step ran from cache. The copies "
              "count read + write; the Taichi copy's write-allocate reads are not counted, so its figure is low, "
              "and memcpy's streaming stores have none.", ""]
    lines += _table(["N", "steps per run", "engine ms/step", "hand kernel", "numpy", "engine / numpy", "best copy GB/s",
                     "engine / bound", "hand / bound"],
                    [[f"{n:,}", f"{row(n, 'engine')['steps_per_run']}"]
                     + [f"{r['ms_per_step']:.3g} ({r['ms_min']:.3g}..{r['ms_max']:.3g})"
                        for r in (row(n, v) for v in ("engine", "hand kernel", "numpy"))]
                     + [f"{row(n, 'numpy')['ms_per_step'] / row(n, 'engine')['ms_per_step']:.1f}x",
                        f"{max(row(n, 'engine')['copy_taichi'], row(n, 'engine')['copy_numpy']) / 1e9:.1f}",
                        f"{row(n, 'engine')['rate'] / row(n, 'engine')['bound_rate']:.2f}",
                        f"{row(n, 'hand kernel')['rate'] / row(n, 'engine')['bound_rate']:.2f}"]
                     for n in dict.fromkeys(r["n"] for r in through)])
    lines += ["", "Render (512 x 512):", ""] + fig("render.png", "render")
    lines += _table(["case", "variant", "count", "ms (spread)", "per second"],
                    [[r["case"], r["variant"], f"{r['count']:,}", f"{r['ms']:.3g} ({r['ms_min']:.3g}..{r['ms_max']:.3g})",
                      f"{r['rate']:.3g}"] for r in render_rows])
    lines += ["", "NumPy does the same work as the engine: perspective projection of float32 positions, the in-frame "
              "test and the accumulation (np.bincount, one per tap, times the colour). NumPy has no baseline here "
              "for gaussian sprites, streaks or strands.", ""]
    lines += ["Per preset at its defaults, 512 x 384:", ""] + fig("presets.png", "presets")
    lines += _table(["preset", "integrator x substeps", "particles", "simulate ms", "render ms", "encode ms (GIF)"],
                    [[r["preset"], f"{r['integrator']} x {r['substeps']}", f"{r['particles']:,}",
                      f"{r['simulate_ms']:.3g} ({r['simulate_min']:.3g}..{r['simulate_max']:.3g})",
                      f"{r['render_ms']:.3g} ({r['render_min']:.3g}..{r['render_max']:.3g})",
                      f"{r['encode_ms']:.3g}"] for r in frames])
    lines += ["", "## 6. Per preset: the cheapest integrator that meets the tolerance", ""]
    if choices:
        lines += ["Each preset states TOLERANCE_M (the largest position error at a frame time it accepts) and its "
                  "default INTEGRATOR and SUBSTEPS; the search (fx/bench_presets.py) tries every integrator from its "
                  "automatic (stability) substep count up, cheapest first (cost: force evaluations per particle per "
                  "frame), against RK4 at many substeps, from a warm state over 1 s (0.5 s for the chaotic "
                  "confetti and hair). tests/bench_suite.py checks that each default still meets its tolerance "
                  "and that nothing cheaper does.", ""]
        lines += _table(["preset", "tolerance (m)", "cheapest meeting it", "cost", "preset default", "agree",
                         "reference (RK4 substeps, own error m)"],
                        [[name, _fmt(c["tolerance"]), c["best"].label if c["best"] else "none found",
                          c["best"].cost if c["best"] else "-", c["default"].label,
                          "yes" if c["best"] and (c["best"].integrator, c["best"].substeps) ==
                          (c["default"].integrator, c["default"].substeps) else "NO",
                          f"{c['reference_substeps']}, {_fmt(c['reference_error'])}"] for name, c in choices.items()])
        lines += ["", f"Every candidate evaluated: `{rel}/presets_choice.csv`.", ""]
    else:
        lines += ["Not run with --quick (it compiles every integrator for every preset); run `fx bench` without it, "
                  "or `pytest tests/bench_suite.py`, which checks each preset's default against its tolerance.", ""]
    lines += ["## 7. Notes", "",
              "- Work-precision and convergence run in float64: float32 cannot show errors below ~1e-7 of the scene "
              "size, where RK4's order is measured. Float64 steps cost more than the float32 default.",
              "- Small scenes are launch-bound: every substep is one or more kernel launches (~0.1 ms each from "
              "Python here), which is why the timing copies are many identical systems and why throughput flattens "
              "below 1e5 particles.", ""]
    return "\n".join(lines)
