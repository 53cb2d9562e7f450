"""What one variant of a sweep costs on a warm worker, against its frames' own work (`fx bench sweep`
and the report).

A sweep worker re-tunes the effect of its last job when the next differs only in values
(fx.sweep.jobs.warm_effect). Here, in this process, jobs run exactly as a worker runs them
(jobs.render_job), and per variant three things take turns, in one of ORDERS, changed every
variant (the job always before the rebuilt job, so that it re-tunes the previous variant's effect):

- the job, after the previous variant's jobs (re-tuned, when the layout is the same);
- the job with the kept effect dropped first, so that it builds (what every job did before);
- the frames' own work: the same variant built beforehand, untimed, then its frames simulated and
  rendered as the job does (a job encodes nothing: it returns pixels, and the sweep encodes the
  sheet once).

All of it after one untimed round (the kernels' compilation); each figure is the median over the
repeats, and a variant's ratio is its job's median over its own work's. Two sweeps of fireworks
over seeds 0 and 1: VALUES, `spark.drag` (a value: every job after the first re-tunes), and LAYOUT,
`burst.count` (a layout parameter, field(layout=True): each count builds, its second seed re-tunes).
"""

import statistics
import time

TARGET_RATIO = 1.2
PRESET = "fireworks"
SWEEPS = {"values": ("spark.drag=0.8,1.3,1.8,2.3",), "layout": ("burst.count=100,200,400,800",)}
SEEDS = (0, 1)
FULL = dict(frames=60, repeats=5, size=(512, 384), sweeps=("values",))  # the report's
QUICK = dict(frames=20, repeats=1, size=(512, 384), sweeps=("values",))
MODES = ("job", "rebuilt", "own")
ORDERS = (("job", "rebuilt", "own"), ("own", "job", "rebuilt"), ("job", "own", "rebuilt"))


def variants(sweep: str, frames: int, size, animated: bool = False) -> list:
    """(label, Job) of each variant of one of SWEEPS, in the sweep's order."""
    import effects
    from fx.sweep import grid
    from fx.sweep.jobs import Job

    model = effects.get(PRESET).params
    axes, cells = grid.product(model, SWEEPS[sweep], SEEDS)
    names = grid.short_names([axis.key for axis in axes if axis.varied])
    jobs = [Job(str(cell.index), PRESET, cell.sets, cell.seed, 30.0, size, frames, animated) for cell in cells]
    return [(grid.label(cell, names, True), job) for cell, job in zip(cells, jobs)]


def own_work(job) -> float:
    """Seconds of the job's frames alone: simulated and rendered on an effect built beforehand."""
    import effects
    from render.renderer import renderer_for

    preset = effects.get(job.preset)
    effect = preset.build_from(preset.parameters(toml=job.toml, sets=job.sets), seed=job.seed, fps=job.fps)
    scene, view, renderer = effect.scene, effect.view, renderer_for(*job.size)
    start = time.perf_counter()
    for _ in range(job.frames):
        scene.advance()
        if job.animated:
            renderer.render(scene, view)
    if not job.animated:
        renderer.render(scene, view)
    return time.perf_counter() - start


def _run(mode: str, job) -> tuple[float, bool]:
    """(seconds, re-tuned) of one turn."""
    from fx.errors import FxError
    from fx.sweep import jobs

    if mode == "own":
        return own_work(job), False
    if mode == "rebuilt":
        jobs.release_warm_effect()
    result = jobs.render_job(job)
    if result.error:
        raise FxError(f"sweep job {job.sets} failed: {result.error}")
    return result.seconds, result.retuned


def measure(frames: int, repeats: int, size, sweeps=("values", "layout"), animated: bool = False, log=None):
    """One row per variant of each sweep: medians of the job, the rebuilt job and the own work (s)."""
    from fx.sweep import jobs

    rows = []
    try:
        for sweep in sweeps:
            cells = variants(sweep, frames, size, animated)
            samples = {label: {mode: [] for mode in MODES} for label, _ in cells}
            retuned = {}
            for repeat in range(repeats + 1):  # the first round is untimed
                if log:
                    log(f"  sweep variants: {sweep}, {'untimed round' if not repeat else f'run {repeat} of {repeats}'}")
                jobs.release_warm_effect()  # every round starts as a worker's first job does
                for k, (label, job) in enumerate(cells):
                    for mode in ORDERS[(k + repeat) % len(ORDERS)]:
                        seconds, tuned = _run(mode, job)
                        if repeat:
                            samples[label][mode].append(seconds)
                        if mode == "job":
                            retuned[label] = tuned
            for label, job in cells:
                medians = {mode: statistics.median(samples[label][mode]) for mode in MODES}
                rows.append(
                    dict(
                        sweep=sweep,
                        variant=label,
                        sets=" ".join(job.sets),
                        retuned=retuned[label],
                        frames=frames,
                        job_s=medians["job"],
                        rebuilt_s=medians["rebuilt"],
                        own_s=medians["own"],
                        ratio=medians["job"] / medians["own"],
                        rebuilt_ratio=medians["rebuilt"] / medians["own"],
                    )
                )
    finally:
        jobs.release_warm_effect()
    return rows


def target(rows) -> list:
    """[target, measured, verdict]: every re-tuned variant of the value-only sweep within TARGET_RATIO
    of its frames' own work (from the rows alone)."""
    tuned = [r for r in rows if r["sweep"] == "values" and r["retuned"]]
    if not tuned:
        return [f"a re-tuned sweep variant <= {TARGET_RATIO}x its frames' own work", "no re-tuned variant", "NOT met"]
    worst = max(tuned, key=lambda r: r["ratio"])
    return [
        f"a re-tuned sweep variant (value-only, warm worker) <= {TARGET_RATIO}x its frames' own work, every variant",
        f"{worst['ratio']:.2f}x at the most ({worst['variant']}; {len(tuned)} of "
        f"{sum(r['sweep'] == 'values' for r in rows)} re-tuned, median "
        f"{statistics.median(r['ratio'] for r in tuned):.2f}x)",
        "met" if worst["ratio"] <= TARGET_RATIO else "NOT met",
    ]


def table(rows) -> list[str]:
    """The printed table: per variant, the job, the rebuilt job, the own work and the ratios."""
    lines = [
        f"{'sweep':<7} {'variant':<22} {'job':>8} {'re-tuned':>8} {'rebuilt':>8} {'own work':>8} "
        f"{'job/own':>8} {'rebuilt/own':>11}"
    ]
    for r in rows:
        lines.append(
            f"{r['sweep']:<7} {r['variant']:<22} {r['job_s']:8.3f} {'yes' if r['retuned'] else 'no':>8} "
            f"{r['rebuilt_s']:8.3f} {r['own_s']:8.3f} {r['ratio']:7.2f}x {r['rebuilt_ratio']:10.2f}x"
        )
    target_text, measured, verdict = target(rows)
    return lines + ["", f"Target: {target_text}: {measured}: {verdict}"]
