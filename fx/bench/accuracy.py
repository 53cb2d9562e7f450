"""The accuracy half of the report, in float64 in a process of its own (one process holds one
precision, and RK4's orders are measured down to errors of 1e-10, far below float32's resolution);
fx.bench.report runs it as

    python -m fx.bench.accuracy OUT_DIR [--quick] [--arch cpu|gpu] [--threads N]

and it writes OUT_DIR/convergence.csv (every problem x integrator x substep count: errors, force
evaluations, wall time), OUT_DIR/stability_axes.csv, stability_map.csv and stability_theory.csv
(the measured largest stable step against stiffness and drag, beside fx.stability's theory) and
OUT_DIR/accuracy_meta.json.
"""

import argparse
import json
import math
import statistics
import sys
import time
import warnings
from pathlib import Path

import numpy as np

import fx
from fx import stability
from fx.bench import problems as bp
from fx.bench.tables import write_csv
from fx.errors import NumericalError
from fx.files import atomic
from fx.integrators import INTEGRATORS

CONVERGENCE_FIELDS = (
    "problem",
    "integrator",
    "substeps",
    "h",
    "order_theory",
    "stable",
    "error",
    "energy_error",
    "radius_error",
    "max_strain",
    "energy_gain",
    "evaluations",
    "frame_ms",
    "frame_ms_min",
    "frame_ms_max",
    "run_ms",
    "repeats",
    "copies",
)


def sweep(problems, quick: bool, repeats: int, copies: int, timed_frames: int, log=print) -> list[dict]:
    """Every problem x integrator x substep count: error at frame times, force evaluations per
    particle for the run, wall time per frame (median, min, max of `repeats` runs of
    `timed_frames` frames) and for the run (frames x the median)."""
    rows = []
    for problem in problems:
        exact = problem.exact()
        for name, order in problem.orders.items():
            start = time.perf_counter()
            integrator = INTEGRATORS[name]()
            sim, observe = problem.build(integrator, copies)
            snap = sim.snapshot()
            for substeps in problem.substeps(name, quick):
                track = bp.run(sim, observe, snap, substeps, problem.frames)
                row = dict(
                    problem=problem.name,
                    integrator=name,
                    substeps=substeps,
                    h=1 / bp.FPS / substeps,
                    order_theory=order,
                    stable=track is not None,
                    copies=copies,
                    repeats=0,
                    evaluations=bp.work_per_substep(integrator) * substeps * problem.frames,
                )
                if track is None:
                    row["error"] = math.inf
                else:
                    pos, vel = track
                    row["error"] = float(np.max(np.linalg.norm(pos - exact, axis=2)))
                    row.update(problem.extras(pos, vel))
                    times = bp.time_run(sim, snap, substeps, min(timed_frames, problem.frames), repeats)
                    median = statistics.median(times)
                    row.update(
                        frame_ms=1e3 * median,
                        frame_ms_min=1e3 * min(times),
                        frame_ms_max=1e3 * max(times),
                        run_ms=1e3 * median * problem.frames,
                        repeats=repeats,
                    )
                rows.append(row)
            log(f"  {problem.name:<8} {name:<17} {time.perf_counter() - start:5.1f} s")
    return rows


# ------------------------------------------------------------------ stability


def _theory_step(name: str, omega: float, gamma: float) -> float:
    """The exact largest stable step of the linear test problem (without the engine's caution that
    Euler and Midpoint may not count on damping the forces only bound from above)."""
    if name == "exponential":
        return math.inf
    if name == "xpbd":  # springs are implicit constraints there; other forces as symplectic Euler
        return math.inf if omega > 0.0 else stability.symplectic_euler_step(0.0, gamma)
    if name == "symplectic_euler":
        return stability.symplectic_euler_step(omega, gamma)
    return stability.largest_stable_step(INTEGRATORS[name]().amplification, omega, gamma)


class StabilityBank:
    """A bank of independent linear test systems in one simulation, stepped at several steps h
    (h = dt / substeps, so the kernels compile once), each run from the same start.

    family "spring": oscillators x'' = -omega^2 x - gamma x' (m = 1, a rest-length-1 spring to a
    pinned anchor, displaced 1 cm); "drag": particles under linear drag at rate gamma (m = 1/gamma).
    bounded(substeps, steps) says per system whether its amplitude stayed within 2x of its start.
    """

    def __init__(self, family, name, omega, gamma, dt):
        n = len(omega)
        self.family, self.omega = family, np.asarray(omega, float)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            if family == "spring":
                anchors = np.zeros((n, 3))
                anchors[:, 1] = 3.0 * np.arange(n)
                pos = np.empty((2 * n, 3))
                pos[0::2], pos[1::2] = anchors, anchors + [1.01, 0, 0]
                p = fx.Particles(capacity=2 * n)
                p.add(pos=pos, mass=1.0, pinned=np.arange(2 * n) % 2 == 0)
                forces = [
                    fx.Springs(
                        [(2 * k, 2 * k + 1) for k in range(n)], rest=1.0, ks=self.omega**2, kd=np.broadcast_to(gamma, n)
                    )
                ]
            else:
                p = fx.Particles(capacity=n)
                p.add(pos=np.zeros((n, 3)), vel=np.tile([1.0, 0, 0], (n, 1)), mass=1.0 / np.asarray(gamma, float))
                forces = [fx.Drag(1.0)]
            self.sim = fx.Simulation(
                p, forces=forces, integrator=INTEGRATORS[name](), dt=dt, substeps=1, allow_unstable=True
            )
        self.start = self.sim.snapshot()

    def bounded(self, substeps: int, steps: int) -> np.ndarray:
        """Whether each system's largest amplitude over the second half of `steps` substeps stayed
        within 2x of that over the first half (a stable orbit revisits the same ellipse, however
        elongated; |R| = 1 + 0.5 % doubles it) and within 100x of its start, and finite."""
        sim, p = self.sim, self.sim.particles
        calls = max(2, steps // substeps)
        first, second = None, None
        with warnings.catch_warnings(), np.errstate(over="ignore", invalid="ignore"):
            warnings.simplefilter("ignore", RuntimeWarning)
            sim.configure(substeps=substeps)
            sim.restore(self.start)
            start = self._amplitude(p)
            for call in range(calls):
                try:
                    sim.step()
                except NumericalError:
                    pass  # those systems blew up and keep their last finite values; the rest go on
                amp = self._amplitude(p)
                if call < calls // 2:
                    first = amp if first is None else np.maximum(first, amp)
                else:
                    second = amp if second is None else np.maximum(second, amp)
            # a system that blew up early is frozen at its last finite (huge) values: the cap catches it
            return np.isfinite(second) & (second <= 2.0 * first) & (second <= 100.0 * start)

    def _amplitude(self, p):
        x = p.array("pos").astype(np.float64)
        v = p.array("vel").astype(np.float64)
        if self.family == "spring":
            dx = x[1::2, 0] - x[0::2, 0] - 1.0
            return np.sqrt(dx**2 + (v[1::2, 0] / self.omega) ** 2)
        return np.abs(v[:, 0])


def stable_threshold(rates, h, bounded):
    """h x the largest rate below the first unbounded one (inf if all are bounded, 0 if none)."""
    if bounded.all():
        return math.inf
    first = int(np.argmin(bounded))
    return 0.0 if first == 0 else float(h * rates[first - 1])


STEPS = 320  # substeps per stability run: |R| = 1 + 0.2 % doubles the amplitude in that many


def stability_axes(quick: bool) -> list[dict]:
    """Measured largest stable h*omega (undamped springs) and h*gamma (pure drag) at several steps h
    on a grid of rates 1.2 % apart (2 % in quick mode), with the theory."""
    rows = []
    dt = 1 / 15
    substeps = (2, 4) if quick else (1, 2, 4, 8, 16, 32)
    h_max, h_min = dt / substeps[0], dt / substeps[-1]
    rates = np.exp(np.arange(math.log(1e-3 / h_max), math.log(10.0 / h_min), math.log(1.02 if quick else 1.012)))
    families = {
        "spring": ("euler", "symplectic_euler", "midpoint", "rk4", "xpbd"),
        "drag": ("euler", "symplectic_euler", "midpoint", "rk4", "exponential"),
    }
    for family, names in families.items():
        for name in names:
            theory = _theory_step(name, 1.0, 0.0) if family == "spring" else _theory_step(name, 0.0, 1.0)
            bank = StabilityBank(family, name, rates, 0.0 if family == "spring" else rates, dt)
            for s in substeps:
                h = dt / s
                measured = stable_threshold(rates, h, bank.bounded(s, STEPS))
                rows.append(
                    dict(
                        family=family,
                        integrator=name,
                        h=h,
                        measured=measured,
                        theory=theory,
                        steps=STEPS,
                        grid_top=float(h * rates[-1]),
                    )
                )
    return rows


def _theory_stable(name: str, h: float, omega, gamma) -> np.ndarray:
    """Whether step h is stable for x'' = -omega^2 x - gamma x' (arrays): |R(h lambda)| <= 1 for
    both eigenvalues, or symplectic Euler's h^2 omega^2 + 2 h gamma <= 4."""
    omega, gamma = np.asarray(omega, float), np.asarray(gamma, float)
    if name == "symplectic_euler":
        return h * h * omega**2 + 2 * h * gamma <= 4.0
    root = np.sqrt((gamma**2 - 4 * omega**2).astype(complex))
    amplification = INTEGRATORS[name]().amplification
    lam = np.stack([(-gamma + root) / 2, (-gamma - root) / 2])
    return np.all(np.abs(amplification(h * lam)) <= 1.0 + 1e-12, axis=0)


def theory_boundary(name: str, h: float, gammas) -> np.ndarray:
    """Per damping rate, the largest omega at which step h is stable (bisection in log omega;
    stability falls with omega at fixed gamma for these methods); 0 where none is."""
    gammas = np.asarray(gammas, float)
    low, high = np.full(len(gammas), -6.0), np.full(len(gammas), 8.0)  # log10 omega
    if not _theory_stable(name, h, 1e-6, gammas).any():
        return np.zeros(len(gammas))
    for _ in range(60):
        mid = 0.5 * (low + high)
        ok = _theory_stable(name, h, 10.0**mid, gammas)
        low, high = np.where(ok, mid, low), np.where(ok, high, mid)
    return np.where(_theory_stable(name, h, 1e-6, gammas), 10.0**low, 0.0)


MAP_INTEGRATORS = ("euler", "symplectic_euler", "rk4")


def stability_map(quick: bool) -> tuple[list[dict], list[dict]]:
    """Measured stability on a (stiffness, damping) grid of oscillators (m = 1) at 30 and 60 fps,
    with the theory per cell; and the theory's boundary omega(gamma) on a fine gamma grid."""
    rows, boundary = [], []
    size = 20 if quick else 48
    omegas = np.geomspace(1.0, 400.0, size)
    gammas = np.geomspace(0.1, 400.0, size)
    om, ga = (a.ravel() for a in np.meshgrid(omegas, gammas, indexing="ij"))
    fine = np.geomspace(0.1, 400.0, 200)
    for name in MAP_INTEGRATORS:
        bank = StabilityBank("spring", name, om, ga, 1 / 30)
        for fps, s in ((30, 1), (60, 2)):
            h = 1.0 / fps
            bounded = bank.bounded(s, STEPS)
            theory = _theory_stable(name, h, om, ga)
            for w, g, ok, th in zip(om, ga, bounded, theory):
                rows.append(
                    dict(
                        integrator=name,
                        fps=fps,
                        h=h,
                        omega=float(w),
                        gamma=float(g),
                        measured_stable=int(ok),
                        theory_stable=int(th),
                    )
                )
            for g, w in zip(fine, theory_boundary(name, h, fine)):
                boundary.append(dict(integrator=name, fps=fps, h=h, gamma=float(g), omega=float(w)))
    return rows, boundary


def _arguments(argv):
    parser = argparse.ArgumentParser(prog="python -m fx.bench.accuracy")
    parser.add_argument("out")
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--arch", choices=("cpu", "gpu"), default="cpu")
    parser.add_argument("--threads", type=int, default=None)
    return parser.parse_args(argv)


def _meta(runtime, problems, copies: int, repeats: int) -> dict:
    """accuracy_meta.json: the run's settings, each problem's description and the references' checks."""
    strand = next(p for p in problems if p.name == "strand")
    contact = next(p for p in problems if p.name == "contact")
    return dict(
        backend=runtime.backend,
        precision=runtime.precision,
        threads=runtime.threads,
        copies=copies,
        repeats=repeats,
        problems=[
            dict(
                name=p.name,
                title=p.title,
                parameters=p.parameters,
                reference=p.reference,
                measure=p.measure,
                frames=p.frames,
                scale=p.scale,
                orders={k: (None if math.isinf(v) else v) for k, v in p.orders.items()},
            )
            for p in problems
        ],
        strand_reference_check=strand.reference_check(),
        strand_reference_substeps=strand.reference_substeps(),
        contact_restitution=contact.trajectory(np.array([1.0]))[2],
    )


def main(argv=None) -> int:
    args = _arguments(argv)
    out = Path(args.out)
    runtime = fx.init(arch=args.arch, precision="f64", threads=args.threads)
    started = time.perf_counter()
    problems = bp.problems(args.quick)
    copies, repeats = (16, 5) if args.quick else (1024, 5)

    def log(text):
        print(text, file=sys.stderr, flush=True)

    rows = sweep(problems, args.quick, repeats, copies, 2 if args.quick else 5, log)
    write_csv(out / "convergence.csv", rows, CONVERGENCE_FIELDS)
    t_conv = time.perf_counter() - started
    write_csv(out / "stability_axes.csv", stability_axes(args.quick))
    cells, boundary = stability_map(args.quick)
    write_csv(out / "stability_map.csv", cells)
    write_csv(out / "stability_theory.csv", boundary)
    log(f"  stability maps {time.perf_counter() - started - t_conv:5.1f} s")
    meta = _meta(runtime, problems, copies, repeats)
    meta["seconds"] = time.perf_counter() - started
    with atomic(out / "accuracy_meta.json") as tmp:
        tmp.write_text(json.dumps(meta, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
