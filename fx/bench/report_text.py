"""report.md, drawn from the report's CSV and JSON files: one function per section."""

import dataclasses
import json
import math
import os
from pathlib import Path

from fx.bench import baselines, latency, summaries, sweep_variants
from fx.bench.encode import psnr_gain
from fx.bench.summaries import FLOOR_RELATIVE, ORDER_SLACK
from fx.bench.tables import read_csv

TARGET_NUMPY_RATIO, TARGET_BOUND_FRACTION = 5.0, 0.7
TARGET_PALETTE_SPEEDUP, TARGET_PSNR_SLACK, TARGET_BLOOM_SHARE = 5.0, 0.5, 0.2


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
    return ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)] + [
        "| " + " | ".join(str(c) for c in row) + " |" for row in rows
    ]


def _verdict(ok) -> str:
    return "met" if ok else "NOT met"


@dataclasses.dataclass
class Inputs:
    """What the sections read: the run's metadata and the rows of its files."""

    folder: Path
    rel: str  # the folder, relative to report.md
    meta: dict
    speed: dict  # speed_meta.json: the bound at the target's N
    choices: dict
    figures: list
    acc: dict  # accuracy_meta.json
    conv: list
    orders: list
    through: list
    render_rows: list
    frames: list
    encode: list  # encode.csv: writers and GIF palettes per preset
    bloom: list  # bloom.csv
    latency: dict  # latency_first.csv, latency_render.csv, latency_retune.csv: {"first": rows, ...}
    variants: list  # sweep_variants.csv: a sweep's variants on a warm worker

    @classmethod
    def load(cls, folder: Path, report: Path, meta: dict, speed: dict, choices: dict, figures: list) -> "Inputs":
        acc = json.loads((folder / "accuracy_meta.json").read_text())
        conv = read_csv(folder / "convergence.csv")
        scales = {p["name"]: p["scale"] for p in acc["problems"]}
        return cls(
            folder=folder,
            rel=os.path.relpath(folder, report.parent),
            meta=meta,
            speed=speed,
            choices=choices,
            figures=figures,
            acc=acc,
            conv=conv,
            orders=summaries.order_table(conv, scales),
            through=read_csv(folder / "throughput.csv"),
            render_rows=read_csv(folder / "render.csv"),
            frames=read_csv(folder / "presets_frames.csv"),
            encode=read_csv(folder / "encode.csv"),
            bloom=read_csv(folder / "bloom.csv"),
            latency={part: read_csv(folder / f"latency_{part}.csv") for part in ("first", "render", "retune")},
            variants=read_csv(folder / "sweep_variants.csv"),
        )

    def fig(self, name: str, alt: str) -> list[str]:
        if name in self.figures:
            return [f"![{alt}]({self.rel}/{name})", ""]
        return [f"({name}: not drawn, matplotlib missing)", ""]

    def row(self, n: int, variant: str) -> dict:
        return next(x for x in self.through if x["n"] == n and x["variant"] == variant)


def header(d: Inputs) -> list[str]:
    meta, acc = d.meta, d.acc
    return [
        f"# fx speed against error ({meta['arch']}{', quick' if meta['quick'] else ''})",
        "",
        f"Machine: {meta['machine']}; {meta['platform']}. Backend {meta['backend']}, threads {meta['threads']}. "
        f"Accuracy sections in float64 ({acc['backend']}), speed sections in float32 (the default). "
        f"python {meta['python']}, taichi {meta['taichi']}, numpy {meta['numpy']}, matplotlib {meta['matplotlib']}, "
        f"fx {meta['fx']}. Took {meta['seconds']:.0f} s (accuracy subprocess {meta['accuracy_seconds']:.0f} s). "
        "Timings exclude JIT compilation (an untimed first call), call ti.sync() before every clock read, and "
        f"are medians of {acc['repeats']} or more runs with min..max spread. The machine may be shared: read "
        "ratios measured in one run rather than absolute times.",
        "",
        "Regenerate everything: `fx bench -o out/bench` (add `--quick` for a smoke run, `--arch gpu` on a GPU "
        f"machine); redraw the figures from the CSVs: `fx bench plots {d.folder}`. Raw data: "
        f"`{d.rel}/*.csv`.",
        "",
    ]


def targets(d: Inputs) -> list[str]:
    speed = d.speed
    n6 = speed["n"]
    at = {r["variant"]: r for r in d.through if r["n"] == n6}
    largest = max(r["n"] for r in d.through)
    last = d.row(largest, "engine")
    numpy_ratio = at["numpy"]["ms_per_step"] / at["engine"]["ms_per_step"]
    bound_fraction = at["engine"]["rate"] / speed["bound_rate"]
    taichi_bound = speed["copy_taichi"] / speed["bytes_per_particle_step"]
    hand_fraction = at["hand kernel"]["rate"] / speed["bound_rate"]
    near = {r["variant"]: r for r in d.render_rows if r["case"].startswith("points, nearest")}
    splat_ratio = near["numpy"]["ms"] / near["engine"]["ms"]
    smooth = [o for o in d.orders if o["problem"] != "contact" and math.isfinite(o["theory"])]
    orders_ok = sum(o["within"] for o in smooth)
    at_largest = (
        f"; at {largest:,} ({baselines.particle_bytes() * largest / 1e6:.0f} MB of particles): "
        f"{last['rate'] / last['bound_rate']:.2f}"
        if largest != n6
        else ""
    )
    return ["## Targets", ""] + _table(
        ["target", "measured", ""],
        [
            [
                f"engine step >= {TARGET_NUMPY_RATIO:g}x NumPy at {n6:,} particles",
                f"{numpy_ratio:.1f}x",
                _verdict(numpy_ratio >= TARGET_NUMPY_RATIO),
            ],
            [
                f"engine step >= {TARGET_BOUND_FRACTION} of the memory-bandwidth bound at {n6:,}",
                f"{bound_fraction:.2f} of the best copy's bandwidth "
                f"({at['engine']['rate'] / taichi_bound:.2f} of a Taichi copy kernel's; "
                f"the hand-written kernel: {hand_fraction:.2f})" + at_largest,
                _verdict(bound_fraction >= TARGET_BOUND_FRACTION),
            ],
            [
                "nearest-pixel splatting >= the NumPy baseline (projection + splat on both sides)",
                f"{splat_ratio:.2f}x NumPy's speed",
                _verdict(splat_ratio >= 1.0),
            ],
            *encoding_targets(d),
            *latency_targets(d),
            [
                f"measured convergence orders within {ORDER_SLACK} of theory (smooth problems)",
                f"{orders_ok} of {len(smooth)}",
                _verdict(orders_ok == len(smooth))
                + (" (--quick: two or three step sizes; the full report judges this)" if d.meta["quick"] else ""),
            ],
        ],
    )


def _cases(d: Inputs) -> dict:
    """preset -> case -> its encode.csv row."""
    out = {}
    for r in d.encode:
        out.setdefault(r["preset"], {})[r["case"]] = r
    return out


def encoding_targets(d: Inputs) -> list[list]:
    """The targets rows of the GIF palette and the bloom."""
    palettes = {name: (c["palette: Pillow per frame"], c["palette: render.palette"]) for name, c in _cases(d).items()}
    speedups = {name: pillow["ms"] / ours["ms"] for name, (pillow, ours) in palettes.items()}
    gains = {name: psnr_gain(ours["psnr"], pillow["psnr"]) for name, (pillow, ours) in palettes.items()}
    slowest, worst = min(speedups, key=speedups.get), min(gains, key=gains.get)
    shares = {b["preset"]: b["share"] for b in d.bloom if b["bloom"] > 0}
    largest = max(shares, key=shares.get) if shares else None
    return [
        [
            f"GIF palette >= {TARGET_PALETTE_SPEEDUP:g}x as fast as Pillow's per-frame quantisation, PSNR within "
            f"{TARGET_PSNR_SLACK} dB of it or better, on every preset",
            f"{speedups[slowest]:.1f}x at the least ({slowest}); PSNR {gains[worst]:+.2f} dB at the least ({worst})",
            _verdict(speedups[slowest] >= TARGET_PALETTE_SPEEDUP and gains[worst] >= -TARGET_PSNR_SLACK)
            + (
                " (--quick: a few frames, where the palette's fixed costs weigh; the full report judges this)"
                if d.meta["quick"]
                else ""
            ),
        ],
        [
            f"bloom <= {TARGET_BLOOM_SHARE} of a frame's render at every preset's defaults (those with bloom)",
            f"{shares[largest]:.2f} at the most ({largest})" if largest else "no preset blooms",
            _verdict(not shares or shares[largest] <= TARGET_BLOOM_SHARE),
        ],
    ]


def latency_targets(d: Inputs) -> list[list]:
    """The targets rows of the time to a picture (fx.bench.latency.targets on the summaries of the rows)."""
    rows = d.latency
    return [
        *latency.targets(
            latency.render_summary(rows["render"]), latency.retune_summary(rows["retune"]), defaults=not d.meta["quick"]
        ),
        _quick_caveat(sweep_variants.target(d.variants), d.meta["quick"]),
    ]


def _quick_caveat(row: list, quick: bool) -> list:
    """A target row, its verdict marked as a --quick run's (one short run) where it is."""
    return row[:2] + [row[2] + (" (--quick: one short run; the full report judges this)" if quick else "")]


def problems(d: Inputs) -> list[str]:
    acc = d.acc
    lines = ["", "## 1. Problems", ""]
    lines += _table(
        ["problem", "parameters", "reference", "error measure"],
        [[p["title"], p["parameters"], p["reference"], p["measure"]] for p in acc["problems"]],
    )
    return lines + [
        "",
        f"The strand's reference (numpy float64 RK4 at {acc['strand_reference_substeps']} substeps per "
        f"frame) differs from the one at half its step by {_fmt(acc['strand_reference_check'])} m. "
        f"The contact reference's first-bounce restitution: {acc['contact_restitution']:.4f} "
        f"(textbook exp(-zeta pi / sqrt(1 - zeta^2)) = {math.exp(-0.1 * math.pi / math.sqrt(0.99)):.4f}). "
        f"Every problem runs {acc['copies']} identical copies in one simulation, so wall time measures "
        "particle work and not only kernel launches; errors are copy 0's.",
        "",
    ]


def convergence(d: Inputs) -> list[str]:
    lines = ["## 2. Convergence", ""] + d.fig("convergence.png", "convergence")
    lines += [
        "Local orders log2(e(h) / e(h/2)) from the coarsest halving to the finest; 'measured' is the finest "
        f"one whose error is above the float64 floor ({FLOOR_RELATIVE:g} x the problem's scale).",
        "",
    ]
    lines += _table(
        ["problem", "integrator", "theory", "measured", "local orders", "errors (m)", ""],
        [
            [
                o["problem"],
                o["integrator"],
                "exact" if math.isinf(o["theory"]) else _fmt(o["theory"]),
                _fmt(o["measured"]),
                " ".join(_fmt(x, 3) for x in o["local"]),
                f"{_fmt(o['largest_error'])} .. {_fmt(o['smallest_error'])}",
                ("ok" if o["within"] else "off") if math.isfinite(o["theory"]) else "at rounding",
            ]
            for o in d.orders
        ],
    )
    return lines + [
        "",
        "Contact converges at first order for every method (the dashpot switches on when the ball touches "
        "the floor, so the force jumps inside a step) and unevenly: where the touch-down falls within a step "
        "changes from one step size to the next. Exponential is exact for the spark: its errors are rounding "
        "(and the 1e-12 truncation of its small-z series).",
        "",
    ]


def work_precision(d: Inputs) -> list[str]:
    rows = []
    for p in d.acc["problems"]:
        for s in summaries.speedups_at_equal_error(d.conv, p["name"]):
            costs, fastest = s["costs"], s["fastest"]
            others = ", ".join(
                f"{k} {costs[k]['frame_ms'] / costs[fastest]['frame_ms']:.1f}x "
                f"({costs[k]['evaluations'] / costs[fastest]['evaluations']:.1f}x evals)"
                for k in costs
                if k != fastest
            )
            rows.append(
                [p["name"], _fmt(s["target"]), fastest, f"{costs[fastest]['frame_ms']:.3g} ms/frame", others or "-"]
            )
    lines = ["## 3. Work-precision", ""] + d.fig("work_precision.png", "work precision")
    lines += [
        "Speed-up at equal error (interpolated on the sweep; x = how much slower each other integrator that "
        "reaches the error is than the fastest, in wall time and in force evaluations):",
        "",
    ]
    return lines + _table(["problem", "error (m)", "fastest", "its cost", "the others: slower by"], rows) + [""]


def stability(d: Inputs) -> list[str]:
    axes, agree = summaries.stability_summary(
        read_csv(d.folder / "stability_axes.csv"), read_csv(d.folder / "stability_map.csv")
    )
    lines = ["## 4. Stability", ""] + d.fig("stability.png", "stability") + d.fig("stability_map.png", "stability map")
    lines += [
        f"Measured: the largest step at which a bank of linear systems stays bounded for {axes[0]['steps']} "
        "steps (their largest amplitude in the second half within 2x of that in the first, and within 100x "
        "of the start), on a grid of rates 1.2 % apart, at several steps h; theory from fx.stability "
        "(|R(h lambda)| <= 1; symplectic Euler h^2 w^2 + 2 h g <= 4).",
        "",
    ]
    lines += _table(
        ["test problem", "integrator", "theory h*rate", "measured (median over h)", "spread", "difference"],
        [
            [
                r["family"],
                r["integrator"],
                "none" if r["theory"] == 0 else _fmt(r["theory"], 4),
                _fmt(r["measured"], 4) if math.isfinite(r["measured"]) else f"> {r['grid_top']:g} (all stable)",
                f"{_fmt(r['spread'][0], 4)}..{_fmt(r['spread'][1], 4)}",
                f"{100 * r['relative']:+.1f} %"
                if r["relative"] is not None
                else ("finite-horizon artefact" if r["theory"] == 0 else "-"),
            ]
            for r in axes
        ],
    )
    return lines + [
        "",
        "Damped oscillators on the (stiffness, damping) map: measured stability agrees with the theory in "
        + ", ".join(f"{name} at {fps} fps {a}/{n} cells" for (name, fps), (a, n) in agree.items())
        + " (the rest sit on the boundary, where growth of a fraction of a percent per step does not show in "
        "300 steps).",
        "",
    ]


def throughput(d: Inputs) -> list[str]:
    speed, row = d.speed, d.row
    particle_bytes = baselines.particle_bytes()
    lines = ["## 5. Throughput", ""] + d.fig("throughput.png", "throughput")
    lines += [
        f"Memory-bandwidth bound: {speed['bytes_per_particle_step']} bytes per particle-step (read alive, "
        "pos, vel, 1/m, age, life; write pos, vel, age) over the better of two copies of a large buffer, "
        "measured at every N in the same interleaved repeats as the steps: NumPy's copy (libc memcpy, one "
        "core) and a Taichi kernel copying 16-byte vectors on every core, read + write counted. At "
        f"{speed['n']:,}: NumPy {speed['copy_numpy'] / 1e9:.1f} GB/s, Taichi {speed['copy_taichi'] / 1e9:.1f} "
        f"GB/s, so {speed['bound_rate']:.3g} particle-steps/s. The step touches {particle_bytes} bytes of each "
        f"particle (1e6: {particle_bytes} MB), which stay in cache from one step to the next where they fit, "
        f"while the copies move 2 x {baselines.COPY_MEGABYTES} MB: a fraction above 1 means the step ran from "
        "cache. The copies count read + write; the Taichi copy's write-allocate reads are not counted, so its "
        "figure is low, and memcpy's streaming stores have none.",
        "",
    ]

    def cells(n):
        engine, numpy = row(n, "engine"), row(n, "numpy")
        return (
            [f"{n:,}", f"{engine['steps_per_run']}"]
            + [
                f"{r['ms_per_step']:.3g} ({r['ms_min']:.3g}..{r['ms_max']:.3g})"
                for r in (engine, row(n, "hand kernel"), numpy)
            ]
            + [
                f"{numpy['ms_per_step'] / engine['ms_per_step']:.1f}x",
                f"{max(engine['copy_taichi'], engine['copy_numpy']) / 1e9:.1f}",
                f"{engine['rate'] / engine['bound_rate']:.2f}",
                f"{row(n, 'hand kernel')['rate'] / engine['bound_rate']:.2f}",
            ]
        )

    return lines + _table(
        [
            "N",
            "steps per run",
            "engine ms/step",
            "hand kernel",
            "numpy",
            "engine / numpy",
            "best copy GB/s",
            "engine / bound",
            "hand / bound",
        ],
        [cells(n) for n in dict.fromkeys(r["n"] for r in d.through)],
    )


def render_speed(d: Inputs) -> list[str]:
    lines = ["", "Render (512 x 512):", ""] + d.fig("render.png", "render")
    lines += _table(
        ["case", "variant", "count", "ms (spread)", "per second"],
        [
            [
                r["case"],
                r["variant"],
                f"{r['count']:,}",
                f"{r['ms']:.3g} ({r['ms_min']:.3g}..{r['ms_max']:.3g})",
                f"{r['rate']:.3g}",
            ]
            for r in d.render_rows
        ],
    )
    return lines + [
        "",
        "NumPy does the same work as the engine: perspective projection of float32 positions, the in-frame "
        "test and the accumulation (np.bincount, one per tap, times the colour). NumPy has no baseline here "
        "for gaussian sprites, streaks or strands.",
        "",
    ]


def preset_frames(d: Inputs) -> list[str]:
    lines = ["Per preset at its defaults, 512 x 384:", ""] + d.fig("presets.png", "presets")
    return lines + _table(
        ["preset", "integrator x substeps", "particles", "simulate ms", "render ms", "encode ms (GIF)"],
        [
            [
                r["preset"],
                f"{r['integrator']} x {r['substeps']}",
                f"{r['particles']:,}",
                f"{r['simulate_ms']:.3g} ({r['simulate_min']:.3g}..{r['simulate_max']:.3g})",
                f"{r['render_ms']:.3g} ({r['render_min']:.3g}..{r['render_max']:.3g})",
                f"{r['encode_ms']:.3g}",
            ]
            for r in d.frames
        ],
    )


def _ms_db(row) -> str:
    """A case's ms per frame and the PSNR of what it wrote (none for a PNG)."""
    if row is None:
        return "-"
    if row["psnr"] == "" or row["format"] == "png":
        return f"{row['ms']:.3g}"
    return f"{row['ms']:.3g}, " + ("exact" if row["psnr"] == float("inf") else f"{row['psnr']:.1f} dB")


def encoding(d: Inputs) -> list[str]:
    lines = [
        "",
        "Encoding per preset at its defaults, 512 x 384 (`fx bench encode`): ms per frame of each writer on the "
        f"same {d.encode[0]['frames']} frames, '(before)' the settings it replaced, beside it; PSNR in dB against "
        "the true-colour frames, read back from the file. The GIF palette is render.palette (one median-cut palette "
        "per animation; frames of at most 256 colours keep their own); Pillow's is a median cut per frame.",
        "",
    ]
    rows = []
    for name, c in _cases(d).items():
        rows.append(
            [name]
            + [_ms_db(c.get(case)) for case in ("palette: Pillow per frame", "palette: render.palette")]
            + [
                f"{_ms_db(c.get(before))} -> {_ms_db(c.get(now))}"
                for before, now in (
                    ("gif, Pillow per frame (before)", "gif"),
                    ("png, zlib 6 (before)", "png"),
                    ("mp4, CRF 10 medium (before)", "mp4"),
                )
            ]
            + [_ms_db(c.get("webp"))]
        )
    lines += _table(
        ["preset", "Pillow palettes", "render.palette", "GIF file", "PNG (zlib 6 -> 1)", "MP4", "WebP"], rows
    )
    lines += ["", "Bloom (each frame rendered with its look and with the bloom off, in turn):", ""]
    lines += _table(
        ["preset", "bloom", "render ms", "bloom ms", "share of the render"],
        [
            [b["preset"], _fmt(b["bloom"]), f"{b['render_ms']:.3g}", f"{b['bloom_ms']:.3g}", f"{b['share']:.2f}"]
            if b["bloom"] > 0
            else [b["preset"], "off", f"{b['render_ms']:.3g}", "-", "-"]
            for b in d.bloom
        ],
    )
    return lines


def preset_choices(d: Inputs) -> list[str]:
    lines = ["", "## 6. Per preset: the cheapest integrator that meets the tolerance", ""]
    if not d.choices:
        return lines + [
            "Not run with --quick (it compiles every integrator for every preset); run `fx bench` without it, "
            "or `pytest tests/bench_suite.py`, which checks each preset's default against its tolerance.",
            "",
        ]

    def agree(c):
        return (
            "yes"
            if c["best"]
            and (c["best"].integrator, c["best"].substeps) == (c["default"].integrator, c["default"].substeps)
            else "NO"
        )

    lines += [
        "Each preset states its accuracy contract (PRESET.accuracy: the largest position error at a frame time "
        "it accepts, and its default integrator and substeps); the search (fx/bench/presets.py) tries every "
        "integrator from its automatic (stability) substep count up, cheapest first (cost: force evaluations "
        "per particle per frame), against RK4 at many substeps, from a warm state over 1 s (0.5 s for the chaotic "
        "confetti and hair). tests/bench_suite.py checks that each default still meets its tolerance "
        "and that nothing cheaper does.",
        "",
    ]
    lines += _table(
        [
            "preset",
            "tolerance (m)",
            "cheapest meeting it",
            "cost",
            "preset default",
            "agree",
            "reference (RK4 substeps, own error m)",
        ],
        [
            [
                name,
                _fmt(c["tolerance"]),
                c["best"].label if c["best"] else "none found",
                c["best"].cost if c["best"] else "-",
                c["default"].label,
                agree(c),
                f"{c['reference_substeps']}, {_fmt(c['reference_error'])}",
            ]
            for name, c in d.choices.items()
        ],
    )
    return lines + ["", f"Every candidate evaluated: `{d.rel}/presets_choice.csv`.", ""]


def latency_section(d: Inputs) -> list[str]:
    rows = d.latency
    first, ends, tunes = (
        latency.first_summary(rows["first"]),
        latency.render_summary(rows["render"]),
        latency.retune_summary(rows["retune"]),
    )
    runs = first[0]["runs"] if first else 0
    lines = [
        "## 7. Latency: from a command to a picture",
        "",
        f"Per preset, in fresh processes (`fx bench latency`), medians of {runs} run{'s' if runs != 1 else ''}, the "
        "parts taking turns. Time to the first frame (s), by phase: the interpreter's start, `import fx` (with "
        "render and the presets), fx.init, the build, the kernels' materialisation (Taichi compiling them, or "
        "loading them from its offline cache; 'to IR' is its Python-to-IR part, which Taichi does either way) and "
        "the first frame (a step and a 512 x 384 render); cold: an empty offline cache, warm: the same cache on "
        "the next run.",
        "",
    ]
    lines += _table(
        ["preset", "cache", *latency.FIRST_PARTS, "total", "kernels", "to IR", "bound by"],
        [
            [r["preset"], r["cache"], *(f"{r[p]:.3f}" for p in latency.FIRST_PARTS)]
            + [f"{r['total']:.2f}", r["kernels"], f"{r['to_ir']:.2f}", r["bound"]]
            for r in first
        ],
    )
    lines += [
        "",
        "End to end: `fx render PRESET` (the preset's frames, 512 x 384 GIF), split as `--verbose` prints it, "
        'start-up being the rest (interpreter, imports, fx.init, exit), beside the floor, `python -c "import fx; '
        'fx.init()"`, run just before it; a warm offline cache.',
        "",
    ]
    lines += _table(
        ["preset", "frames", *latency.RENDER_PARTS, "wall", "floor", "x floor", "bound by"],
        [
            [r["preset"], r["frames"], *(f"{r[p]:.2f}" for p in latency.RENDER_PARTS)]
            + [f"{r['wall']:.2f}", f"{r['floor']:.2f}", f"{r['ratio']:.1f}x", r["bound"]]
            for r in ends
        ],
    )
    lines += [
        "",
        "Re-tune: in one process, the first build plus the frames (simulated and rendered) against "
        "`Effect.retune` with a value-only change and a new seed plus the same frames; kernels compiled during "
        "the re-tunes and their frames.",
        "",
    ]
    lines += _table(
        ["preset", "change", "frames", "first build + frames s", "re-tune + frames s", "re-tune alone s", "ratio"]
        + ["kernels"],
        [
            [r["preset"], f"`{r['change']}`", r["frames"], f"{r['first']:.2f}", f"{r['retune']:.2f}"]
            + [f"{r['retune_only']:.3f}", f"{r['ratio']:.2f}", r["kernels"]]
            for r in tunes
        ],
    )
    return lines + variants_section(d)


def variants_section(d: Inputs) -> list[str]:
    """The sweep's variants on a warm worker (fx.bench.sweep_variants)."""
    rows = d.variants
    if not rows:
        return [""]
    lines = [
        "",
        f"A sweep's variants on a warm worker (`fx bench sweep --only variants`): {sweep_variants.PRESET} over "
        f"seeds 0-1, {rows[0]['frames']} frames each (stills, 512 x 384), run here as a worker runs them; per "
        "variant, the job (re-tuning the last job's effect where only values differ), the same job building its "
        "effect (as every job did before), and the frames' own work (simulated and rendered on an effect built "
        "beforehand; a job encodes nothing), in turns, medians in s.",
        "",
    ]
    lines += _table(
        ["sweep", "variant", "re-tuned", "job", "job building", "own work", "job / own", "building / own"],
        [
            [r["sweep"], r["variant"], "yes" if r["retuned"] else "no", f"{r['job_s']:.3f}", f"{r['rebuilt_s']:.3f}"]
            + [f"{r['own_s']:.3f}", f"{r['ratio']:.2f}x", f"{r['rebuilt_ratio']:.2f}x"]
            for r in rows
        ],
    )
    return lines + [""]


def notes(d: Inputs) -> list[str]:
    return [
        "## 8. Notes",
        "",
        "- Work-precision and convergence run in float64: float32 cannot show errors below ~1e-7 of the scene "
        "size, where RK4's order is measured. Float64 steps cost more than the float32 default.",
        "- Small scenes are launch-bound: every substep is one or more kernel launches (~0.1 ms each from "
        "Python here), which is why the timing copies are many identical systems and why throughput flattens "
        "below 1e5 particles.",
        "",
    ]


SECTIONS = (
    header,
    targets,
    problems,
    convergence,
    work_precision,
    stability,
    throughput,
    render_speed,
    preset_frames,
    encoding,
    preset_choices,
    latency_section,
    notes,
)


def write_report(folder: Path, report: Path, meta: dict, speed: dict, choices: dict, figures: list) -> str:
    """report.md's text (the caller writes it)."""
    d = Inputs.load(folder, report, meta, speed, choices, figures)
    return "\n".join(line for section in SECTIONS for line in section(d))
