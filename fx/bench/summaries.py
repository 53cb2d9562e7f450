"""The report's summaries, pure functions of its CSV rows: the measured convergence orders, the
cost at equal error, the stability thresholds against theory, and the bandwidth bound of the
speed section."""

import math
import statistics

import numpy as np

from fx.bench import problems

FLOOR_RELATIVE = 1e-10  # errors below this x the problem's scale are float64 rounding, not truncation
ORDER_SLACK = 0.1


def order_table(rows: list[dict], scales: dict) -> list[dict]:
    """Per problem and integrator: theory, the local orders, the measured (asymptotic) order and
    whether it is within ORDER_SLACK of the theory."""
    out = []
    for key in dict.fromkeys((r["problem"], r["integrator"]) for r in rows):
        mine = sorted((r for r in rows if (r["problem"], r["integrator"]) == key), key=lambda r: r["substeps"])
        substeps, errors = [r["substeps"] for r in mine], [float(r["error"]) for r in mine]
        theory = float(mine[0]["order_theory"])
        floor = FLOOR_RELATIVE * scales[key[0]]
        measured = problems.measured_order(substeps, errors, floor)
        out.append(
            dict(
                problem=key[0],
                integrator=key[1],
                theory=theory,
                local=problems.local_orders(substeps, errors),
                measured=measured,
                smallest_error=min(errors),
                largest_error=max(e for e in errors if math.isfinite(e))
                if any(math.isfinite(e) for e in errors)
                else math.inf,
                within=(math.isfinite(theory) and math.isfinite(measured) and abs(measured - theory) <= ORDER_SLACK),
            )
        )
    return out


def equal_error(rows: list[dict], problem: str, target: float) -> dict:
    """Per integrator, the wall time per frame and force evaluations at error `target`
    (log-log interpolation between the sweep's points; absent if it never gets there)."""
    out = {}
    for name in dict.fromkeys(r["integrator"] for r in rows if r["problem"] == problem):
        pts = sorted(
            (
                r
                for r in rows
                if r["problem"] == problem
                and r["integrator"] == name
                and math.isfinite(float(r["error"]))
                and float(r["error"]) > 0
                and r.get("frame_ms") not in ("", None)
            ),
            key=lambda r: -float(r["error"]),
        )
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
        rows.append(
            dict(
                family=key[0],
                integrator=key[1],
                theory=theory,
                measured=med,
                spread=(min(measured), max(measured)),
                relative=rel,
                grid_top=mine[0]["grid_top"],
                steps=mine[0]["steps"],
            )
        )
    agree = {}
    for key in dict.fromkeys((r["integrator"], r["fps"]) for r in cells):
        mine = [r for r in cells if (r["integrator"], r["fps"]) == key]
        agree[key] = (sum(int(r["measured_stable"]) == int(r["theory_stable"]) for r in mine), len(mine))
    return rows, agree


def speed_summary(rows: list[dict], n: int = 1_000_000) -> dict:
    """The bound at the target's N (or the largest N below it): the copies measured there."""
    n = max(r["n"] for r in rows if r["n"] <= n)
    row = next(r for r in rows if r["n"] == n and r["variant"] == "engine")
    return {key: row[key] for key in ("n", "bound_rate", "bytes_per_particle_step", "copy_taichi", "copy_numpy")}


def speedups_at_equal_error(rows: list[dict], problem: str, per_problem: int = 2) -> list[dict]:
    """At the largest decades of error that two or more integrators reach (at most `per_problem`):
    the fastest integrator there and the cost of each at that error (equal_error)."""
    out = []
    for k in range(1, -16, -1):  # decades of error, the largest first
        target = 10.0**k
        costs = equal_error(rows, problem, target)
        if len(costs) < 2 or len(out) == per_problem:
            continue
        fastest = min(costs, key=lambda name: costs[name]["frame_ms"])
        out.append(dict(target=target, fastest=fastest, costs=costs))
    return out
