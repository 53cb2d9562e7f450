"""`fx bench integrators`: particle-steps/s of every integrator on free particles (the scene of
fx.bench.baselines, one substep), and the strands' speed against error: 2,000 strands x 32
particles released from the horizontal at 30 fps, at 1, 2 and 4 times each integrator's automatic
substeps, their wall time per frame against the largest distance over 0.5 s between a strand's
centre of mass and that of a reference (RK4 at 8x its automatic substeps); the table then names the
integrator that reaches each error target fastest.
"""

import statistics

import numpy as np

import fx
from fx.bench import baselines, timing

STRANDS, NODES = 2000, 32
LENGTH, STRAND_MASS, STIFFNESS, DASHPOT = 0.3, 5e-4, 60.0, 2e-4  # m, kg, N/m, kg/s
FPS, FRAMES = 30, 15  # 0.5 s


def free_particles(n: int, steps: int, repeats: int) -> list[str]:
    """Particle-steps/s of each integrator on n free particles (median of `repeats` runs of `steps`)."""
    variants = {}
    for integrator in (fx.Euler(), fx.SymplecticEuler(), fx.Exponential(), fx.Midpoint(), fx.RK4()):
        sim = baselines.engine_simulation(n, integrator, substeps=1)
        variants[integrator.name] = (sim.step, steps, True)
    samples = timing.interleaved(variants, repeats)
    lines = [
        f"free particles: {n:,}, gravity + wind + drag, one substep of 1/60 s, median of {repeats}",
        "",
        f"{'integrator':<18} {'evals':>5} {'ms/step':>9} {'particle-steps/s':>17}",
    ]
    for name, times in samples.items():
        med = statistics.median(times)
        evals = fx.integrators.INTEGRATORS[name]().evaluations
        lines.append(f"{name:<18} {evals:>5} {med * 1e3:9.3f} {n / med:17.3e}")
    return lines


def _strand_scene(strands: int, integrator, substeps):
    """strands x NODES chains along +x, roots pinned, 5 cm apart in z; returns the simulation."""
    rest = LENGTH / (NODES - 1)
    node = np.arange(NODES)
    pos = np.zeros((strands, NODES, 3))
    pos[:, :, 0] = node * rest
    pos[:, :, 2] = 0.05 * np.arange(strands)[:, None]
    p = fx.Particles(capacity=strands * NODES)
    pinned = np.tile(node == 0, strands)
    p.add(pos=pos.reshape(-1, 3), mass=STRAND_MASS / NODES, pinned=pinned)
    base = (np.arange(strands) * NODES)[:, None]
    pairs = np.stack([base + node[:-1], base + node[1:]], axis=-1).reshape(-1, 2)
    springs = fx.Springs(pairs, rest=rest, ks=STIFFNESS, kd=DASHPOT)
    return fx.Simulation(p, forces=[springs, fx.Gravity()], integrator=integrator, dt=1 / FPS, substeps=substeps)


def _centre_track(sim):
    """Per frame, the centre of mass of strand 0 (the strands are identical and independent)."""
    track, frame_times = [], []
    for _ in range(FRAMES):
        frame_times.append(timing.clock(sim.step))
        pos = sim.particles.array("pos")[:NODES]
        track.append(pos[1:].mean(axis=0))
    return np.array(track), frame_times


def strands() -> list[str]:
    """The strand work-precision table (see the module docstring)."""
    auto = {}
    for integrator in (fx.SymplecticEuler(), fx.RK4(), fx.Midpoint()):
        try:
            auto[integrator.name] = _strand_scene(1, integrator, "auto").substeps
        except fx.StabilityError:
            pass  # Midpoint has no stable step for undamped-enough springs
    auto["xpbd"] = auto["symplectic_euler"]  # no stiffness limit: start where symplectic Euler must
    reference, _ = _centre_track(_strand_scene(1, fx.RK4(), 8 * auto["rk4"]))

    rows = []
    for name, base in auto.items():
        for factor in (1, 2, 4):
            integrator = fx.integrators.INTEGRATORS[name]()
            sim = _strand_scene(STRANDS, integrator, base * factor)
            start = sim.snapshot()
            sim.step()  # compilation, untimed
            sim.restore(start)
            track, times = _centre_track(sim)
            error = float(np.abs(track - reference).max())
            per_frame = statistics.median(times)
            steps = STRANDS * NODES * base * factor
            rows.append((name, base * factor, integrator.evaluations, per_frame, steps / per_frame, error))
    lines = [
        f"strands: {STRANDS:,} x {NODES} particles, stretch springs ks={STIFFNESS} N/m, kd={DASHPOT} kg/s, "
        f"{FPS} fps, {FRAMES / FPS:.1f} s from the horizontal; error: max centre-of-mass distance to the reference",
        "",
        f"{'integrator':<18} {'substeps':>8} {'evals':>5} {'ms/frame':>9} {'particle-steps/s':>17} {'error m':>10}",
    ]
    for name, substeps, evals, per_frame, rate, error in rows:
        lines.append(f"{name:<18} {substeps:>8} {evals:>5} {per_frame * 1e3:9.1f} {rate:17.3e} {error:10.2e}")
    lines.append("")
    for target in (1e-2, 1e-3, 1e-4):
        meeting = [r for r in rows if r[5] <= target]
        if meeting:
            best = min(meeting, key=lambda r: r[3])
            lines.append(
                f"fastest to a strand error <= {target:g} m: {best[0]} with {best[1]} substeps, "
                f"{best[3] * 1e3:.1f} ms/frame"
            )
        else:
            lines.append(f"fastest to a strand error <= {target:g} m: none of the runs")
    return lines
