"""The speed-vs-error report, `fx bench [-o out/bench] [--quick] [--arch cpu|gpu]`: one command
regenerates every section. The accuracy half (fx.bench.accuracy) runs in float64 in a subprocess,
since one process holds one precision; the speed half (fx.bench.speed, fx.bench.presets) runs here
in float32, the engine's default. Then the figures (fx.bench.plots) and report.md
(fx.bench.report_text) are drawn from the CSVs alone. Output: OUT/report.md (OUT/report-gpu.md
for --arch gpu) and OUT/ARCH/ with the CSVs, JSON metadata and PNGs.
"""

import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import fx
from fx.bench import plots, presets, report_text, speed, summaries
from fx.bench.tables import write_csv
from fx.errors import OutputError, ParameterError
from fx.files import atomic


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
    return dict(
        machine=f"{_cpu_model()}, {os.cpu_count()} logical cores",
        platform=platform.platform(),
        arch=runtime.arch,
        backend=runtime.backend,
        threads=runtime.cpu_threads,
        python=platform.python_version(),
        taichi=".".join(map(str, ti.__version__)),
        numpy=np.__version__,
        matplotlib=mpl,
        fx=fx.__version__,
    )


def output_dirs(out, arch: str) -> tuple[Path, Path]:
    """(OUT, OUT/ARCH), checked before any work: OUT's parent must exist (neither is created here)."""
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


def _start(arch: str, threads):
    """fx.init for the speed half; refuses --arch gpu where Taichi fell back to the CPU."""
    runtime = fx.init(arch=arch, threads=threads)
    if arch == "gpu" and runtime.backend in ("x64", "arm64"):
        raise ParameterError("--arch gpu found no CUDA, Vulkan or Metal device on this machine; use --arch cpu")
    return runtime


# ------------------------------------------------------------------ the sections, one step each


def accuracy(folder: Path, quick: bool, arch: str, threads) -> None:
    """The float64 half, in a subprocess: convergence.csv, stability_*.csv, accuracy_meta.json."""
    _log(f"fx bench: accuracy (float64 subprocess) -> {folder}")
    command = [sys.executable, "-m", "fx.bench.accuracy", str(folder.resolve()), "--arch", arch]
    if quick:
        command.append("--quick")
    if threads:
        command += ["--threads", str(threads)]
    done = subprocess.run(command, cwd=Path(__file__).resolve().parents[2])
    if done.returncode != 0:
        raise fx.FxError(
            f"the accuracy subprocess failed with exit code {done.returncode} (command: {' '.join(command)})"
        )


def step_throughput(folder: Path, quick: bool) -> dict:
    """throughput.csv and speed_meta.json (the bound at 1e6); returns the latter."""
    _log("fx bench: step throughput and the memory-bandwidth bound (float32)")
    sizes = (1_000, 10_000, 100_000, 1_000_000) if quick else (1_000, 10_000, 100_000, 1_000_000, 10_000_000)
    # the steps are noisy on a shared machine: more and longer runs in the full report
    rows = speed.throughput(sizes, 5 if quick else 11, _log, particle_steps=5e6 if quick else 2e7)
    write_csv(folder / "throughput.csv", rows)
    speed_meta = summaries.speed_summary(rows)
    (folder / "speed_meta.json").write_text(json.dumps(speed_meta, indent=1))
    return speed_meta


def render_throughput(folder: Path, quick: bool) -> None:
    _log("fx bench: render throughput")
    write_csv(folder / "render.csv", speed.render_throughput(5, n=100_000 if quick else 1_000_000))


def preset_frames(folder: Path, quick: bool) -> None:
    """presets_frames.csv: each preset's ms per frame (simulate, render, encode), one shared renderer."""
    import effects
    import render

    _log("fx bench: per preset: ms per frame")
    renderer = render.Renderer(512, 384)
    rows = [
        presets.frame_split(name, frames=5 if quick else 20, warm=3 if quick else 40, renderer=renderer)
        for name in effects.names()
    ]
    write_csv(folder / "presets_frames.csv", rows)


def encoding(folder: Path, quick: bool) -> None:
    """encode.csv (every writer and GIF palette on each preset's frames) and bloom.csv."""
    import effects
    from fx.bench import encode

    _log("fx bench: per preset: writers, GIF palettes and bloom")
    rows, blooms = encode.run_all(effects.names(), log=_log, **(encode.QUICK if quick else encode.FULL))
    write_csv(folder / "encode.csv", rows)
    write_csv(folder / "bloom.csv", blooms)


def latency(folder: Path, quick: bool, threads) -> None:
    """latency_first.csv, latency_render.csv, latency_retune.csv: per preset, fresh processes."""
    import effects
    from fx.bench import latency as latencies

    _log("fx bench: per preset: latency (fresh processes)")
    settings = latencies.QUICK if quick else latencies.FULL
    rows = latencies.measure(effects.names(), threads=threads, log=_log, **settings)
    for part, part_rows in rows.items():
        write_csv(folder / f"latency_{part}.csv", part_rows)


def sweep_variants(folder: Path, quick: bool) -> None:
    """sweep_variants.csv: a value-only sweep's variants on a warm worker against their frames' own work."""
    from fx.bench import sweep_variants as variants

    _log("fx bench: sweep variants on a warm worker")
    write_csv(folder / "sweep_variants.csv", variants.measure(log=_log, **(variants.QUICK if quick else variants.FULL)))


def preset_choices(folder: Path) -> dict:
    """presets_choice.csv (every candidate evaluated); returns, per preset, the search's choice
    beside the preset's default."""
    import effects

    _log("fx bench: per preset: cheapest integrator meeting the tolerance")
    rows, choices = [], {}
    for name in effects.names():
        search = presets.PresetAccuracy(name)
        best, evaluated = presets.choose(search, log=_log)
        choices[name] = dict(
            best=best,
            default=presets.default_choice(search),
            tolerance=search.tolerance,
            reference_substeps=search.reference_substeps,
            reference_error=search.reference_error(),
            horizon=search.horizon,
        )
        rows += evaluated
    write_csv(folder / "presets_choice.csv", rows)
    return choices


def figures(folder: Path) -> list[str]:
    """The PNGs drawn (none without matplotlib)."""
    try:
        return [f.name for f in plots.make_all(folder)]
    except ImportError:
        _log("fx bench: matplotlib is missing: no figures (pip install -e '.[bench]')")
        return []


def _timed_step(meta: dict, key: str, step, *args):
    """Run one section, recording its wall time as meta[key]."""
    start = time.perf_counter()
    result = step(*args)
    meta[key] = time.perf_counter() - start
    return result


# ------------------------------------------------------------------ the run


def run(out=None, quick: bool = False, arch: str = "cpu", threads=None) -> Path:
    """Run every section and write the report; returns the report's path."""
    started = time.perf_counter()
    out, folder = output_dirs(out if out is not None else "out/bench", arch)
    runtime = _start(arch, threads)
    folder.mkdir(parents=True, exist_ok=True)
    meta = machine(runtime)
    meta["quick"] = quick
    _timed_step(meta, "accuracy_seconds", accuracy, folder, quick, arch, threads)
    speed_meta = _timed_step(meta, "throughput_seconds", step_throughput, folder, quick)
    _timed_step(meta, "render_seconds", render_throughput, folder, quick)
    _timed_step(meta, "frames_seconds", preset_frames, folder, quick)
    _timed_step(meta, "encode_seconds", encoding, folder, quick)
    _timed_step(meta, "latency_seconds", latency, folder, quick, threads)
    _timed_step(meta, "sweep_variants_seconds", sweep_variants, folder, quick)
    # the search compiles every integrator for every preset: the full report only
    choices = {} if quick else _timed_step(meta, "choice_seconds", preset_choices, folder)
    meta.setdefault("choice_seconds", 0.0)
    drawn = figures(folder)
    meta["seconds"] = time.perf_counter() - started
    (folder / "meta.json").write_text(json.dumps(meta, indent=1, default=str))
    report = out / ("report.md" if arch == "cpu" else f"report-{arch}.md")
    text = report_text.write_report(folder, report, meta, speed_meta, choices, drawn)
    with atomic(report) as tmp:
        tmp.write_text(text)
    _log(f"fx bench: wrote {report} and {folder}/ in {meta['seconds']:.0f} s")
    return report
