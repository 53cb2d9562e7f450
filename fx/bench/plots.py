"""The report's figures, drawn from its CSV files only (matplotlib, the `bench` extra):

    fx bench plots OUT/ARCH      # redraw every PNG from the CSVs there

convergence.png, work_precision.png, stability.png, stability_map.png, throughput.png,
render.png, presets.png.
"""

import math
from pathlib import Path

from fx.bench.tables import read_csv
from fx.errors import ParameterError
from fx.files import atomic

COLOURS = {
    "euler": "#d62728",
    "symplectic_euler": "#1f77b4",
    "midpoint": "#ff7f0e",
    "rk4": "#2ca02c",
    "exponential": "#9467bd",
    "xpbd": "#8c564b",
    "engine": "#1f77b4",
    "hand kernel": "#2ca02c",
    "numpy": "#d62728",
}


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _tidy(ax):
    """Log axes without the crowded minor-tick labels."""
    from matplotlib.ticker import NullFormatter

    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.yaxis.set_minor_formatter(NullFormatter())


def _save(fig, path: Path):
    for ax in fig.get_axes():
        _tidy(ax)
    with atomic(path) as tmp:
        fig.savefig(tmp, dpi=110, bbox_inches="tight")


def _finite(rows, key):
    return [r for r in rows if isinstance(r.get(key), (int, float)) and math.isfinite(r[key]) and r[key] > 0]


def convergence(out: Path, rows):
    plt = _pyplot()
    problems = list(dict.fromkeys(r["problem"] for r in rows))
    fig, axes = plt.subplots(1, len(problems), figsize=(4.2 * len(problems), 4.0))
    for ax, problem in zip(axes, problems):
        mine = [r for r in rows if r["problem"] == problem]
        for name in dict.fromkeys(r["integrator"] for r in mine):
            pts = _finite([r for r in mine if r["integrator"] == name], "error")
            if pts:
                ax.loglog([r["h"] for r in pts], [r["error"] for r in pts], "o-", ms=3, color=COLOURS[name], label=name)
        hs = sorted({r["h"] for r in mine})
        errs = [r["error"] for r in _finite(mine, "error")]
        if hs and errs:
            top, h0 = max(errs), hs[-1]
            for order, style in ((1, ":"), (2, "--"), (4, "-.")):
                ax.loglog([hs[0], h0], [top * (hs[0] / h0) ** order, top], style, color="grey", lw=0.8)
                ax.annotate(f"slope {order}", (hs[0], top * (hs[0] / h0) ** order), fontsize=7, color="grey")
        ax.set_title(problem)
        ax.set_xlabel("step h (s)")
        ax.grid(True, which="both", alpha=0.2)
    axes[0].set_ylabel("max position error over frames (m)")
    axes[0].legend(fontsize=7)
    fig.suptitle("Convergence: error against step (float64), reference slopes 1, 2, 4")
    _save(fig, out / "convergence.png")
    plt.close(fig)


def work_precision(out: Path, rows):
    plt = _pyplot()
    problems = list(dict.fromkeys(r["problem"] for r in rows))
    fig, axes = plt.subplots(2, len(problems), figsize=(4.2 * len(problems), 7.5))
    for col, problem in enumerate(problems):
        mine = [r for r in rows if r["problem"] == problem]
        for name in dict.fromkeys(r["integrator"] for r in mine):
            pts = _finite(_finite([r for r in mine if r["integrator"] == name], "error"), "frame_ms")
            if not pts:
                continue
            axes[0, col].loglog(
                [r["error"] for r in pts], [r["frame_ms"] for r in pts], "o-", ms=3, color=COLOURS[name], label=name
            )
            axes[1, col].loglog(
                [r["error"] for r in pts], [r["evaluations"] for r in pts], "o-", ms=3, color=COLOURS[name], label=name
            )
        axes[0, col].set_title(problem)
        axes[0, col].legend(fontsize=6)
        axes[1, col].set_xlabel("max position error (m)")
        for ax in axes[:, col]:
            ax.grid(True, which="both", alpha=0.2)
            ax.invert_xaxis()
    axes[0, 0].set_ylabel("wall time per frame (ms)")
    axes[1, 0].set_ylabel("force evaluations per particle per run")
    fig.suptitle("Work-precision: cost against error (float64; lower right is better)")
    _save(fig, out / "work_precision.png")
    plt.close(fig)


def stability(out: Path, rows):
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    for ax, family, label in (
        (axes[0], "spring", "stiffness k = m omega^2 (N/m, m = 1 kg)"),
        (axes[1], "drag", "drag rate gamma = c/m (1/s)"),
    ):
        mine = [r for r in rows if r["family"] == family]
        for name in dict.fromkeys(r["integrator"] for r in mine):
            pts = [r for r in mine if r["integrator"] == name]
            finite = [r for r in pts if math.isfinite(r["measured"]) and r["measured"] > 0]
            rate = [r["measured"] / r["h"] for r in finite]
            x = [w * w for w in rate] if family == "spring" else rate
            ax.loglog(x, [r["h"] for r in finite], "o", ms=5, color=COLOURS[name], label=f"{name} measured")
            theory = pts[0]["theory"]
            xs = [10.0**e for e in range(-1, 8)] if family == "spring" else [10.0**e for e in range(-1, 5)]
            if math.isfinite(theory) and theory > 0:
                ys = [theory / (math.sqrt(v) if family == "spring" else v) for v in xs]
                ax.loglog(xs, ys, "-", color=COLOURS[name], lw=0.8, label=f"{name} theory {theory:.3g}/rate")
            unbounded = [r for r in pts if math.isinf(r["measured"])]
            if unbounded:
                ax.annotate(
                    f"{name}: stable to h*rate = {unbounded[0]['grid_top']:g} (theory: unconditional)",
                    (0.02, 0.04 + 0.06 * list(COLOURS).index(name) / 6),
                    xycoords="axes fraction",
                    fontsize=7,
                    color=COLOURS[name],
                )
        for fps, style in ((30, "--"), (60, ":")):
            ax.axhline(1 / fps, color="black", ls=style, lw=0.8)
            ax.annotate(f"{fps} fps frame", (ax.get_xlim()[0] if ax.get_xlim()[0] > 0 else 1, 1.05 / fps), fontsize=7)
        ax.set_xlabel(label)
        ax.set_ylabel("largest stable step h (s)")
        ax.grid(True, which="both", alpha=0.2)
        ax.legend(fontsize=6, loc="upper right")
    axes[0].set_title("undamped spring (Euler, RK2: no stable step)", fontsize=10)
    axes[1].set_title("pure drag", fontsize=10)
    fig.suptitle("Largest stable step: measured (dots) and theory (lines)")
    _save(fig, out / "stability.png")
    plt.close(fig)


def stability_map(out: Path, cells, boundary):
    plt = _pyplot()
    names = list(dict.fromkeys(r["integrator"] for r in cells))
    fig, axes = plt.subplots(1, len(names), figsize=(4.6 * len(names), 4.3))
    for ax, name in zip(axes, names):
        for fps, marker, colour in ((30, "s", "#1f77b4"), (60, "o", "#ff7f0e")):
            mine = [r for r in cells if r["integrator"] == name and r["fps"] == fps and r["measured_stable"]]
            ax.scatter(
                [r["omega"] ** 2 for r in mine],
                [r["gamma"] for r in mine],
                s=6 if fps == 30 else 2,
                marker=marker,
                color=colour,
                alpha=0.5,
                label=f"measured stable at {fps} fps",
            )
            line = [r for r in boundary if r["integrator"] == name and r["fps"] == fps and r["omega"] > 0]
            ax.loglog(
                [r["omega"] ** 2 for r in line],
                [r["gamma"] for r in line],
                "-",
                color=colour,
                lw=1.2,
                label=f"theory boundary, {fps} fps",
            )
        ax.set_xlim(1, 400.0**2)
        ax.set_ylim(0.1, 400)
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_title(name)
        ax.set_xlabel("stiffness k (N/m, m = 1 kg)")
        ax.grid(True, which="both", alpha=0.2)
    axes[0].set_ylabel("damping c (kg/s)")
    axes[0].legend(fontsize=7, loc="lower left")
    fig.suptitle("Stability map: damped oscillators, measured (dots) and theory (lines)")
    _save(fig, out / "stability_map.png")
    plt.close(fig)


def throughput(out: Path, rows):
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 4.3))
    for name in dict.fromkeys(r["variant"] for r in rows):
        pts = [r for r in rows if r["variant"] == name]
        ax.loglog([r["n"] for r in pts], [r["rate"] for r in pts], "o-", color=COLOURS.get(name), label=name)
        ax.fill_between(
            [r["n"] for r in pts],
            [r["rate_low"] for r in pts],
            [r["rate_high"] for r in pts],
            color=COLOURS.get(name),
            alpha=0.15,
        )
    engine = [r for r in rows if r["variant"] == "engine"]
    ns = [r["n"] for r in engine]
    ax.loglog(ns, [r["bound_rate"] for r in engine], "k--", lw=0.8, label="bandwidth bound (best copy)")
    ax.loglog(
        ns,
        [r["copy_taichi"] / r["bytes_per_particle_step"] for r in engine],
        ":",
        color="grey",
        lw=0.8,
        label="bound from the Taichi copy",
    )
    ax.loglog(
        ns,
        [0.7 * r["bound_rate"] for r in engine],
        "-.",
        color="black",
        lw=0.6,
        alpha=0.6,
        label="0.7 x bound (the target)",
    )
    ax.set_xlabel("particles N")
    ax.set_ylabel("particle-steps per second")
    ax.set_title("Step throughput: gravity + wind + drag, symplectic Euler")
    ax.grid(True, which="both", alpha=0.2)
    ax.legend(fontsize=8)
    _save(fig, out / "throughput.png")
    plt.close(fig)


def render_rates(out: Path, rows):
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7.5, 3.8))
    labels = [f"{r['case']}\n{r['variant']}" for r in rows]
    ax.barh(range(len(rows)), [r["rate"] for r in rows], color=[COLOURS.get(r["variant"]) for r in rows])
    ax.set_yticks(range(len(rows)), labels, fontsize=7)
    ax.set_xscale("log")
    ax.set_xlabel("primitives per second (512 x 512)")
    ax.invert_yaxis()
    ax.grid(True, axis="x", which="both", alpha=0.2)
    ax.set_title("Render throughput: engine against NumPy doing the same work")
    _save(fig, out / "render.png")
    plt.close(fig)


def presets(out: Path, rows):
    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 3.5))
    names = [r["preset"] for r in rows]
    left = [0.0] * len(rows)
    for key, colour in (("simulate", "#1f77b4"), ("render", "#ff7f0e"), ("encode", "#2ca02c")):
        values = [r[f"{key}_ms"] for r in rows]
        ax.barh(names, values, left=left, color=colour, label=key)
        left = [a + b for a, b in zip(left, values)]
    ax.set_xlabel("ms per frame (median)")
    ax.set_title("Per preset: simulate, render, encode (GIF)")
    ax.legend(fontsize=8)
    ax.invert_yaxis()
    _save(fig, out / "presets.png")
    plt.close(fig)


def make_all(out: Path) -> list[Path]:
    """Every figure whose CSV is in `out`; returns the PNGs written."""
    out = Path(out)
    made = []
    jobs = [
        ("convergence.csv", convergence),
        ("convergence.csv", work_precision),
        ("stability_axes.csv", stability),
        ("render.csv", render_rates),
        ("presets_frames.csv", presets),
    ]
    for name, fn in jobs:
        if (out / name).exists():
            fn(out, read_csv(out / name))
    if (out / "stability_map.csv").exists() and (out / "stability_theory.csv").exists():
        stability_map(out, read_csv(out / "stability_map.csv"), read_csv(out / "stability_theory.csv"))
    if (out / "throughput.csv").exists():
        throughput(out, read_csv(out / "throughput.csv"))
    for png in ("convergence", "work_precision", "stability", "stability_map", "throughput", "render", "presets"):
        if (out / f"{png}.png").exists():
            made.append(out / f"{png}.png")
    return made


CSVS = (
    "convergence.csv",
    "stability_axes.csv",
    "stability_map.csv",
    "throughput.csv",
    "render.csv",
    "presets_frames.csv",
)


def redraw(folder: Path) -> list[Path]:
    """`fx bench plots FOLDER`: make_all, after checking that FOLDER holds the report's CSVs and
    that matplotlib is installed (ParameterError otherwise, before anything is drawn)."""
    if not folder.is_dir():
        raise ParameterError(
            f"the folder {str(folder)!r} does not exist; give the report's data folder, e.g. out/bench/cpu"
        )
    if not any((folder / name).exists() for name in CSVS):
        raise ParameterError(
            f"the folder {str(folder)!r} holds none of the report's CSV files ({', '.join(CSVS)}); run `fx bench` first"
        )
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        raise ParameterError("matplotlib is missing: pip install -e '.[bench]'") from None
    return make_all(folder)
