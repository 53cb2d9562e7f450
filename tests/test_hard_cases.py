"""The numerically hard cases (docs/numerics.md, "The hard cases": T1 to T10), on the real kernels.

Each test states its analytic reference. Tolerances depend on the precision this process runs in
(float32 here; tests/test_precision.py reruns this file in float64, where the tight ones apply).
"""

import math

import numpy as np
import pytest
from helpers import PRECISION, by_precision, pool, unstable_simulation

import fx

# ---------------------------------------------------------------------------------------- helpers


def oscillators(ks, kd=0.0, mass=1.0, x0=0.1):
    """Bobs on zero-rest-length springs to pinned anchors: x'' = -(ks/m) x - (kd/m) x'.

    Anchor k sits at (0, 3k, 0), its bob at anchor + (x0, 0, 0). Returns (pool, springs); bob k is
    slot 2k + 1.
    """
    ks = np.atleast_1d(np.asarray(ks, dtype=float))
    n = len(ks)
    anchors = np.stack([np.zeros(n), 3.0 * np.arange(n), np.zeros(n)], axis=1)
    pos = np.empty((2 * n, 3))
    pos[0::2], pos[1::2] = anchors, anchors + [x0, 0, 0]
    masses = np.empty(2 * n)
    masses[0::2], masses[1::2] = 1.0, np.broadcast_to(mass, n)
    p = fx.Particles(capacity=2 * n)
    p.add(pos=pos, mass=masses, pinned=np.arange(2 * n) % 2 == 0)
    springs = fx.Springs([(2 * k, 2 * k + 1) for k in range(n)], rest=0.0, ks=ks, kd=kd)
    return p, springs


def bob_offsets(p):
    """(displacement from anchor, velocity) of every bob, from the fields directly (fast)."""
    pos, vel = p.array("pos").astype(np.float64), p.array("vel").astype(np.float64)
    return pos[1::2] - pos[0::2], vel[1::2]


def amplitude(p, omega):
    """sqrt(|x|^2 + |v|^2 / omega^2) per bob: constant for the exact undamped motion."""
    dx, v = bob_offsets(p)
    return np.sqrt(np.sum(dx**2, axis=1) + np.sum(v**2, axis=1) / np.asarray(omega) ** 2)


# ------------------------------------------------------------------ T1: undamped spring energy


def test_t1_symplectic_euler_energy_stays_within_h_omega_without_drift():
    h = 0.1
    omega = np.array([0.1, 1.0, 5.0])  # h omega = 0.01, 0.1, 0.5
    p, springs = oscillators(ks=omega**2)
    sim = fx.Simulation(p, forces=[springs], integrator=fx.SymplecticEuler(), dt=h, substeps=1)
    energy = []
    for _ in range(1000):  # 80 periods of the fastest, 1.6 of the slowest
        dx, v = bob_offsets(p)
        energy.append(0.5 * np.sum(v**2, axis=1) + 0.5 * omega**2 * np.sum(dx**2, axis=1))
        sim.step()
    energy = np.array(energy)
    deviation = np.abs(energy / energy[0] - 1.0)
    assert np.all(deviation.max(axis=0) <= h * omega), deviation.max(axis=0)
    # no drift: for the fastest (80 periods) the deviation's envelope over the last quarter is that
    # of the first quarter (explicit Euler would have grown 1.25^1000-fold)
    # (the envelope is sampled at discrete phases, so the two maxima differ by ~1e-5 anyway)
    early, late = deviation[:250, 2].max(), deviation[-250:, 2].max()
    assert late <= early * (1 + 1e-3), (early, late)


def test_t1_explicit_euler_energy_grows_by_exactly_one_plus_h2_omega2_per_step():
    h, steps = 0.1, 60
    omega = np.array([0.1, 1.0, 5.0])
    p, springs = oscillators(ks=omega**2)
    sim = unstable_simulation(p, forces=[springs], integrator=fx.Euler(), dt=h, substeps=1)
    dx, v = bob_offsets(p)
    e0 = 0.5 * np.sum(v**2, axis=1) + 0.5 * omega**2 * np.sum(dx**2, axis=1)
    sim.run(steps)
    dx, v = bob_offsets(p)
    e = 0.5 * np.sum(v**2, axis=1) + 0.5 * omega**2 * np.sum(dx**2, axis=1)
    np.testing.assert_allclose(e / e0, (1 + (h * omega) ** 2) ** steps, rtol=by_precision(1e-4, 1e-9))


# ------------------------------------------------------------------ T2: stability thresholds

H = 0.01
BOUNDS = [0.98, 1.02]  # run each case at 2 % inside and 2 % outside the theoretical bound


def _grows(sim, p, omega, steps=150):
    """Amplitude after `steps` over the initial one, per bob; inf for the bob that overflowed. The
    NaN sentinel stops the run then, and names it: it keeps its last finite values, so it is known
    by the error, and every other bob is judged where it got to."""
    start = amplitude(p, omega)
    try:
        sim.run(steps)
    except fx.NumericalError as error:
        assert error.count == 1 and error.particle % 2 == 1, error  # one bob (odd ids; anchors are even)
        grown = amplitude(p, omega) / start
        grown[error.particle // 2] = np.inf
        return grown
    return amplitude(p, omega) / start


def test_t2_symplectic_euler_undamped_threshold_is_two_over_omega():
    omega = 2.0 * np.array(BOUNDS) / H  # h omega = 1.96 and 2.04
    p, springs = oscillators(ks=omega**2)
    sim = unstable_simulation(p, forces=[springs], integrator=fx.SymplecticEuler(), dt=H, substeps=1)
    inside, outside = _grows(sim, p, omega)
    assert inside < 10 and outside > 1e6


def test_t2_symplectic_euler_damped_threshold_solves_h2w2_plus_2hg_equals_4():
    gamma = 20.0
    bound = H / np.array(BOUNDS)  # we want the theoretical bound at h/0.98 and h/1.02
    omega = np.sqrt((4.0 - 2.0 * bound * gamma) / bound**2)
    p, springs = oscillators(ks=omega**2, kd=gamma)
    sim = unstable_simulation(p, forces=[springs], integrator=fx.SymplecticEuler(), dt=H, substeps=1)
    inside, outside = _grows(sim, p, omega)
    assert inside < 10 and outside > 1e6


def test_t2_rk4_undamped_threshold_is_2_sqrt2_over_omega():
    omega = 2.0 * math.sqrt(2.0) * np.array(BOUNDS) / H
    p, springs = oscillators(ks=omega**2)
    sim = unstable_simulation(p, forces=[springs], integrator=fx.RK4(), dt=H, substeps=1)
    inside, outside = _grows(sim, p, omega)
    assert inside < 1.0 and outside > 1e6


def test_t2_explicit_euler_damped_threshold_is_gamma_over_omega2():
    # h gamma = 1 (underdamped: gamma < 2 omega); |R|^2 = 1 + h gamma (h omega^2 / gamma - 1)
    gamma = 1.0 / H
    omega = np.sqrt(gamma * np.array(BOUNDS) / H)
    p, springs = oscillators(ks=omega**2, kd=gamma)
    sim = unstable_simulation(p, forces=[springs], integrator=fx.Euler(), dt=H, substeps=1)
    inside, outside = _grows(sim, p, omega, steps=1000)  # |R| = 0.990 and 1.010 per step
    assert inside < 1e-3 and outside > 1e3


@pytest.mark.parametrize(
    "integrator, limit",
    [(fx.Euler(), 2.0), (fx.SymplecticEuler(), 2.0), (fx.RK4(), 2.785293)],
    ids=["euler", "symplectic_euler", "rk4"],
)
def test_t2_drag_threshold(integrator, limit):
    # f = -c v on masses m: gamma = c / m; bound h gamma < limit (2 for the Euler methods, 2.785 for RK4)
    gamma = limit * np.array(BOUNDS) / H
    p = pool([[0, 0, 0], [1, 0, 0]], vel=[[1, 0, 0], [1, 0, 0]], mass=1.0 / gamma)
    sim = unstable_simulation(p, forces=[fx.Drag(1.0)], integrator=integrator, dt=H, substeps=1)
    sim.run(300)  # per step: Euler methods 0.96 and 1.04, RK4 0.92 and 1.09
    speed = np.abs(sim.state()["vel"][:, 0])
    assert speed[0] < 1e-3 and speed[1] > 1e3


def _chain(n_links=50, length=0.5, mass=1e-3, k=98.1, along=(0.0, -1.0, 0.0), masses=None, kd=0.0):
    """A chain of n_links springs hanging from a pinned node; returns (pool, springs, rest)."""
    rest = length / n_links
    direction = np.asarray(along, dtype=float)
    pos = np.arange(n_links + 1)[:, None] * rest * direction
    node_mass = np.full(n_links + 1, mass / n_links) if masses is None else masses
    p = fx.Particles(capacity=n_links + 1)
    p.add(pos=pos, mass=node_mass, pinned=np.arange(n_links + 1) == 0)
    springs = fx.Springs([(j, j + 1) for j in range(n_links)], rest=rest, ks=k, kd=kd)
    return p, springs, rest


def _chain_omega_max(n_links, k, m):
    """Largest eigenfrequency of the axial chain: the pinned-top, free-tip 1D Laplacian k/m."""
    lap = 2 * np.eye(n_links) - np.eye(n_links, k=1) - np.eye(n_links, k=-1)
    lap[-1, -1] = 1.0
    return math.sqrt(np.linalg.eigvalsh(lap).max() * k / m)


@pytest.mark.parametrize("bound", BOUNDS)
def test_t2_fifty_link_chain_threshold_is_two_over_omega_max(bound):
    n, k = 50, 98.1
    omega_unit = _chain_omega_max(n, k, 1.0)
    m = (omega_unit * H / (2.0 * bound)) ** 2  # puts 2 / omega_max at h / bound
    p, springs, rest = _chain(n, length=n * 0.01, k=k, along=(1, 0, 0), masses=np.full(n + 1, m))
    rng = np.random.default_rng(1)
    state = p.state()
    kick = np.zeros((n + 1, 3))
    kick[1:, 0] = rng.normal(0, 1e-4, n)
    sim = unstable_simulation(p, forces=[springs], integrator=fx.SymplecticEuler(), dt=H, substeps=1)
    p.update(p.slots_of(state["id"]), pos=state["pos"] + kick)
    try:
        sim.run(300)
        stretch = np.abs(np.diff(p.array("pos")[:, 0]) - rest).max()
    except fx.NumericalError:
        stretch = np.inf
    if bound < 1:
        assert stretch < 1e-2  # the kick was 1e-4 per node
    else:
        assert stretch > 1.0


@pytest.mark.parametrize(
    "integrator", [fx.SymplecticEuler(), fx.RK4(), fx.Midpoint(), fx.Euler()], ids=lambda i: i.name
)
def test_t2_auto_substeps_respect_the_true_threshold(integrator):
    # a damped chain at 30 fps: the chosen substep must sit inside the exact bound for its omega_max
    n, k, mass, kd = 50, 98.1, 1e-3, 0.002
    p, springs, rest = _chain(n, k=k, mass=mass, kd=kd)
    if integrator.needs_damping:
        # Euler and Midpoint are stable on an oscillator only through its damping, and the forces
        # report an upper bound on damping: the guard refuses rather than trust it
        with pytest.raises(fx.StabilityError, match="has no stable step for this scene"):
            fx.Simulation(p, forces=[springs, fx.Gravity()], integrator=integrator, dt=1 / 30)
        return
    sim = fx.Simulation(p, forces=[springs, fx.Gravity()], integrator=integrator, dt=1 / 30)
    report = sim.stability()
    m = mass / n
    omega = _chain_omega_max(n, k, m)
    gamma_true = omega**2 * kd / k  # the dashpot's rate on the stiffest mode
    h_true = integrator.stable_step(omega, gamma_true)
    assert report.auto and report.step <= h_true and report.step <= report.bound
    assert report.limiting_force.startswith("Springs(")
    sim.run(3)
    assert np.all(np.isfinite(sim.state()["pos"]))


def test_t2_fixed_substeps_beyond_the_bound_are_refused():
    p, springs, _ = _chain()
    with pytest.raises(
        fx.StabilityError,
        match=r"substep 0.03333 s .* exceeds the symplectic_euler stability bound 0.000\d+ s set by Springs",
    ):
        fx.Simulation(p, forces=[springs], integrator=fx.SymplecticEuler(), dt=1 / 30, substeps=1)
    with pytest.raises(fx.StabilityError, match=r"euler has no stable step for this scene"):
        fx.Simulation(p, forces=[springs], integrator=fx.Euler(), dt=1 / 30)
    with pytest.warns(RuntimeWarning, match="exceeds the symplectic_euler stability bound"):
        fx.Simulation(p, forces=[springs], dt=1 / 30, substeps=1, allow_unstable=True)


def test_t2_new_masses_set_through_update_re_check_the_substeps():
    # one free particle on a spring to a pinned one: omega^2 = ks / m (the pinned end adds nothing),
    # symplectic Euler's bound 2 / omega; 100 x lighter is 10 x faster and needs ceil(dt / (0.9 * 2 / omega))
    p = pool([[0, 0, 0], [0, 1, 0]], mass=1.0, pinned=[True, False])
    ks, dt = 1000.0, 1 / 30
    sim = fx.Simulation(p, forces=[fx.Springs([(0, 1)], rest=1.0, ks=ks)], dt=dt)
    assert sim.substeps == 1
    version = p.version
    p.update(p.slots_of([1]), vel=[[0.1, 0, 0]])  # no new rates: no re-check
    assert p.version == version
    p.update(p.slots_of([1]), mass=[0.01], inv_mass=[100.0])
    sim.step()
    omega = math.sqrt(ks / 0.01)
    assert sim.stability().omega == pytest.approx(omega, rel=1e-6)
    assert sim.substeps == math.ceil(dt / (0.9 * 2 / omega)) == 6
    sim.run(30)
    assert np.all(np.abs(sim.state()["pos"]) < 2.0)  # still stable


def test_t2_quadratic_drag_is_re_checked_as_particles_speed_up():
    # pushed by F through f = -c2 |v| v from 100 m/s toward the terminal sqrt(F / c2) = 141 m/s, the
    # drag rate gamma = 2 c2 |v| / m rises from 100 to 141 1/s; symplectic Euler keeps h gamma <= 1,
    # so the automatic substeps go from ceil(100 / 30) = 4 to ceil(141.4 / 30) = 5
    c2, force, dt = 0.5, 1e4, 1 / 30
    p = pool([[0, 0, 0]], vel=[[100.0, 0, 0]], mass=1.0)
    sim = fx.Simulation(p, forces=[fx.Constant(force=(force, 0, 0)), fx.Drag(0.0, quadratic=c2)], dt=dt)
    assert sim.substeps == 4
    sim.run(60)
    speed = float(np.linalg.norm(sim.state()["vel"][0]))
    assert speed == pytest.approx(math.sqrt(force / c2), rel=1e-4)
    assert sim.stability().gamma == pytest.approx(2 * c2 * speed, rel=1e-6)
    assert sim.substeps == 5


# ------------------------------------------------------------------ T3/T4: projectile, drag + wind

G = np.array([0.0, -9.81, 0.0])


def test_t3_projectile_at_frame_rate():
    h, n = 1 / 30, 30
    v0 = np.array([10.0, 30.0, 0.0])
    exact = v0 * 1.0 + 0.5 * G * 1.0**2
    results = {}
    for integrator in (fx.Exponential(), fx.SymplecticEuler(), fx.Euler()):
        p = pool([[0, 0, 0]], vel=[v0])
        sim = fx.Simulation(p, forces=[fx.Gravity(G)], integrator=integrator, dt=h)
        sim.run(n)
        results[integrator.name] = sim.state()["pos"][0] - exact
    np.testing.assert_allclose(results["exponential"], 0, atol=by_precision(3e-5, 1e-12))
    # symplectic Euler lands g h t / 2 = 0.1635 m low, explicit Euler as far high
    np.testing.assert_allclose(results["symplectic_euler"], 0.5 * G * h * 1.0, atol=by_precision(3e-5, 1e-12))
    np.testing.assert_allclose(results["euler"], -0.5 * G * h * 1.0, atol=by_precision(3e-5, 1e-12))


TAUS = np.array([1.0, 0.1, 0.02, 0.0125])  # h / tau = 0.033 ... 2.67 at 30 fps


def _spark_scene(integrator, substeps="auto"):
    """Sparks under gravity, wind (rate k = 0.5/s toward w) and drag c/m toward rest:
    a = (g + k w) - v / tau with 1/tau = k + c/m, so the terminal velocity is (g + k w) tau."""
    wind_rate, wind = 0.5, np.array([2.0, 0.0, 0.0])
    mass = 1.0 / (1.0 / TAUS - wind_rate)
    v0 = np.tile([10.0, 30.0, 0.0], (len(TAUS), 1))
    p = pool(np.zeros((len(TAUS), 3)), vel=v0, mass=mass)
    sim = fx.Simulation(
        p,
        forces=[fx.Gravity(G), fx.Wind(wind, coupling=wind_rate), fx.Drag(1.0)],
        integrator=integrator,
        dt=1 / 30,
        substeps=substeps,
    )
    terminal = (G + wind_rate * wind)[None, :] * TAUS[:, None]
    return sim, v0, terminal


def _closed_form(t, v0, terminal):
    decay = np.exp(-t / TAUS)[:, None]
    vel = terminal + (v0 - terminal) * decay
    pos = terminal * t + (v0 - terminal) * TAUS[:, None] * (1 - decay)
    return pos, vel


def _max_error_over_frames(sim, v0, terminal, frames=60):
    worst = 0.0
    for frame in range(1, frames + 1):
        sim.step()
        pos, _ = _closed_form(frame / 30, v0, terminal)
        worst = max(worst, np.abs(sim.state()["pos"] - pos).max())
    return worst


def test_t4_exponential_is_exact_at_any_h_over_tau():
    sim, v0, terminal = _spark_scene(fx.Exponential())
    assert sim.substeps == 1
    error = _max_error_over_frames(sim, v0, terminal)
    assert error <= by_precision(2e-5, 1e-10), error
    _, vel = _closed_form(2.0, v0, terminal)
    np.testing.assert_allclose(sim.state()["vel"], vel, atol=by_precision(2e-5, 1e-10))


def test_t4_explicit_methods_substep_or_refuse_when_h_over_tau_is_large():
    # tau = 0.0125 s: h gamma = 2.67 at 30 fps, beyond symplectic Euler's 2 (refused) but inside
    # RK4's 2.785 (accepted, though it then rings); auto substeps also keep h gamma <= 1 for the
    # Euler methods, so a velocity never overshoots its terminal value and flips sign
    with pytest.raises(fx.StabilityError, match=r"exceeds the symplectic_euler stability bound 0.025 s set by Drag"):
        _spark_scene(fx.SymplecticEuler(), substeps=1)
    sim, v0, terminal = _spark_scene(fx.SymplecticEuler())
    assert sim.substeps == 3  # 1/30 s x 80/s = 2.67 -> 3 substeps of h gamma = 0.89
    assert _max_error_over_frames(sim, v0, terminal) < 0.5
    sim, v0, terminal = _spark_scene(fx.RK4(), substeps=1)  # accepted: 2.67 < 2.785, but it rings
    assert _max_error_over_frames(sim, v0, terminal) < 0.5  # R(-2.67) = 0.84 where e^-2.67 = 0.07
    sim, v0, terminal = _spark_scene(fx.RK4())
    assert sim.substeps == 2  # auto keeps the 10 % margin: 2.67 > 0.9 x 2.785
    assert _max_error_over_frames(sim, v0, terminal) < 0.05


def test_t4_exponential_refuses_forces_it_cannot_solve_exactly():
    p = pool([[0, 0, 0], [1, 0, 0]])
    with pytest.raises(
        fx.ParameterError, match=r"Exponential is exact only for .*this scene also has Springs\(1 springs"
    ):
        fx.Simulation(p, forces=[fx.Gravity(), fx.Springs([(0, 1)])], integrator=fx.Exponential())
    with pytest.raises(fx.ParameterError, match=r"also has Drag\(c=0.1, quadratic=0.2\)"):
        fx.Simulation(p, forces=[fx.Drag(0.1, quadratic=0.2)], integrator=fx.Exponential())


# ------------------------------------------------------------------ T5: convergence orders


@pytest.mark.f64
@pytest.mark.parametrize(
    "integrator", [fx.Euler(), fx.SymplecticEuler(), fx.Midpoint(), fx.RK4()], ids=lambda i: i.name
)
def test_t5_convergence_orders(integrator):
    # damped 1 Hz spring, zeta = 0.04, 2 s, errors at frame times (30 fps), h = 1/30 / S
    omega, zeta, x0 = 2 * math.pi, 0.04, 0.1
    omega_d = omega * math.sqrt(1 - zeta**2)
    frames = 60
    t = np.arange(1, frames + 1) / 30

    def exact(t):
        return x0 * np.exp(-zeta * omega * t) * (np.cos(omega_d * t) + zeta * omega / omega_d * np.sin(omega_d * t))

    substeps = [8, 16, 32, 64] if integrator.order < 4 else [2, 4, 8, 16]
    errors = []
    for s in substeps:
        p, springs = oscillators(ks=omega**2, kd=2 * zeta * omega, x0=x0)
        sim = fx.Simulation(p, forces=[springs], integrator=integrator, dt=1 / 30, substeps=s, allow_unstable=True)
        worst = 0.0
        for frame in range(frames):
            sim.step()
            worst = max(worst, abs(bob_offsets(p)[0][0, 0] - exact(t[frame])))
        errors.append(worst)
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert abs(orders[-1] - integrator.order) <= 0.1, (errors, orders)


# ------------------------------------------------------------------ T6: hanging chain statics


def test_t6_hanging_chain_statics():
    # N = 50 links, L = 0.5 m, M = 1 g, k = 98.1 N/m (1 % top strain). Link j (from the top) carries
    # (N - j + 1) m g, so the tip sags to L + m g N (N + 1) / (2 k) = 0.50255 m
    n, length, mass, k = 50, 0.5, 1e-3, 98.1
    m, g = mass / n, 9.81
    p, springs, rest = _chain(n, length, mass, k, kd=1e-3)
    sim = fx.Simulation(p, forces=[springs, fx.Gravity((0, -g, 0)), fx.Drag(2.8e-3)], dt=1 / 30)
    sim.run(60)
    y = p.array("pos")[:, 1].astype(np.float64)
    tip = -y[-1]
    assert tip == pytest.approx(length + m * g * n * (n + 1) / (2 * k), rel=1e-4)
    strain = (-np.diff(y) - rest) / rest
    expected = (n - np.arange(n)) * m * g / (k * rest)  # 0.01 at the top ... 0.0002 at the bottom
    np.testing.assert_allclose(strain, expected, rtol=by_precision(0.05, 1e-4), atol=by_precision(2e-5, 0))


# ------------------------------------------------------------------ T7: hair whip


def _whip(integrator, substeps="auto", kd=0.0):
    """The T6 chain released horizontally from rest at 30 fps for 1.5 s:
    (simulation, max strain, max energy gain over E0 in units of M g L / 2), sampled per frame."""
    n, length, mass, k, g = 50, 0.5, 1e-3, 98.1, 9.81
    p, springs, rest = _chain(n, length, mass, k, along=(1, 0, 0), kd=kd)
    sim = fx.Simulation(
        p, forces=[springs, fx.Gravity((0, -g, 0))], integrator=integrator, dt=1 / 30, substeps=substeps
    )
    m = mass / n

    def energy():
        pos, vel = p.array("pos").astype(np.float64), p.array("vel").astype(np.float64)
        stretch = np.linalg.norm(np.diff(pos, axis=0), axis=1) - rest
        return 0.5 * m * np.sum(vel[1:] ** 2) + m * g * np.sum(pos[1:, 1]) + 0.5 * k * np.sum(stretch**2)

    e0, worst_strain, worst_gain = energy(), 0.0, -np.inf
    for _ in range(45):
        sim.step()
        pos = p.array("pos").astype(np.float64)
        worst_strain = max(worst_strain, np.max(np.abs(np.linalg.norm(np.diff(pos, axis=0), axis=1) / rest - 1)))
        worst_gain = max(worst_gain, energy() - e0)
    return sim, worst_strain, worst_gain / (mass * g * length / 2)


@pytest.mark.parametrize(
    "integrator, substeps, energy_slack",
    [
        # 83 substeps (the bound on omega_max = 4427 rad/s); float32 rounding adds ~0.5 %
        (fx.SymplecticEuler(), "auto", by_precision(0.01, 1e-3)),
        (fx.RK4(), "auto", by_precision(0.01, 1e-3)),  # 58 substeps of 4 evaluations
        # XPBD needs small steps to be elastic (at 80 it gains ~10 % of the swing energy); in float32
        # its position differences over h = 1e-4 s lose digits and it gains ~2 % even at 320
        (fx.XPBD(), 320, by_precision(0.03, 1e-3)),
    ],
    ids=["symplectic_euler", "rk4", "xpbd"],
)
def test_t7_hair_whip(integrator, substeps, energy_slack):
    # the T6 chain (with a light dashpot, zeta ~ 0.007 on its stiffest mode) released horizontally;
    # reference (numerics.md E5, h = 1e-5 s): max strain 0.112. Energy: E(t) <= E0 + slack x M g L / 2
    sim, strain, gain = _whip(integrator, substeps, kd=3e-4)
    assert np.all(np.isfinite(sim.state()["pos"]))
    assert strain <= 1.2 * 0.112, strain
    assert gain <= energy_slack, gain


# ------------------------------------------------------------------ T9: ground contact


def _drop(zeta):
    """1 g dropped from 1 m onto a penalty floor k_c = 1e3 N/m: (restitution, lowest y).

    The fall is ballistic, so the particle starts 5 mm above the floor with the speed it would have
    gained falling from 1 m. h = 2.6e-4 s = t_c / 12 (contact time t_c = pi sqrt(m / k) = 3.1 ms).
    Restitution: the speed at y = 0 after the bounce over the one before, sqrt(v^2 + 2 g y) once
    the particle is out of contact again.
    """
    m, k, g, y0 = 1e-3, 1e3, 9.81, 0.005
    c = 2 * zeta * math.sqrt(k * m)
    v_in = math.sqrt(2 * g * 1.0)
    p = pool([[0, y0, 0]], vel=[[0, -math.sqrt(2 * g * (1.0 - y0)), 0]], mass=m)
    floor = fx.PlaneWall(point=(0, 0, 0), normal=(0, 1, 0), stiffness=k, damping=c)
    sim = fx.Simulation(p, forces=[fx.Gravity((0, -g, 0)), floor], dt=math.pi * math.sqrt(m / k) / 12, substeps=1)
    lowest, touched = y0, False
    while True:
        sim.step()
        y, vy = float(p.array("pos")[0, 1]), float(p.array("vel")[0, 1])
        lowest = min(lowest, y)
        touched = touched or y < 0
        if touched and y > 0:
            return math.sqrt(vy * vy + 2 * g * y) / v_in, lowest


def test_t9_penalty_contact_restitution_and_penetration():
    # penetration v sqrt(m / k) = 4.43 mm and e = 1 without damping; e = exp(-zeta pi / sqrt(1 - zeta^2))
    m, k, v_in = 1e-3, 1e3, math.sqrt(2 * 9.81 * 1.0)
    e, lowest = _drop(zeta=0.0)
    assert e == pytest.approx(1.0, rel=0.02)
    assert -lowest == pytest.approx(v_in * math.sqrt(m / k), rel=0.05)
    zeta = 0.1
    e, _ = _drop(zeta)
    assert e == pytest.approx(math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2)), rel=0.02)  # 0.729


def test_t9_contact_step_beyond_two_sqrt_m_over_k_is_flagged():
    p = pool([[0, 1, 0]], mass=1e-3)
    floor = fx.PlaneWall(stiffness=1e3)
    with pytest.raises(fx.StabilityError, match=r"bound 0.002 s set by PlaneWall"):
        fx.Simulation(p, forces=[fx.Gravity(), floor], dt=1 / 30, substeps=1)


# ------------------------------------------------------------------ T10: vortex tracer


@pytest.mark.parametrize(
    "integrator, limit", [(fx.Euler(), None), (fx.Midpoint(), 0.10), (fx.RK4(), 1e-3)], ids=["euler", "midpoint", "rk4"]
)
def test_t10_vortex_tracer(integrator, limit):
    # rigid vortex W = 2 pi rad/s, 30 fps, 10 s, radius 1; Euler's radius grows (1 + W^2 h^2)^(n / 2) = 626
    w, h, n = 2 * math.pi, 1 / 30, 300
    p = pool([[1, 0, 0]])
    vortex = fx.Advect(fx.Vortex(angular_velocity=w))
    sim = unstable_simulation(p, forces=[vortex], integrator=integrator, dt=h, substeps=1)
    sim.run(n)
    radius = float(np.linalg.norm(sim.state()["pos"][0]))
    if limit is None:
        assert radius == pytest.approx((1 + (w * h) ** 2) ** (n / 2), rel=by_precision(1e-3, 1e-9))
    else:
        assert abs(radius - 1) <= limit, radius
    np.testing.assert_allclose(np.linalg.norm(sim.state()["vel"][0]), w * radius, rtol=1e-5)  # v = u(x)


def test_t10_auto_substeps_refuse_euler_and_accept_rk4_on_a_vortex():
    vortex = fx.Advect(fx.Vortex(angular_velocity=2 * math.pi))
    with pytest.raises(fx.StabilityError, match="no stable step"):
        fx.Simulation(pool([[1, 0, 0]]), forces=[vortex], integrator=fx.SymplecticEuler(), dt=1 / 30)
    sim = fx.Simulation(pool([[1, 0, 0]]), forces=[vortex], integrator=fx.RK4(), dt=1 / 30)
    assert sim.substeps == 1 and sim.stability().bound == pytest.approx(2.8284 / (2 * math.pi), rel=1e-3)


# ------------------------------------------------------------------ T11: degenerate springs and NaN


def test_t11_coincident_and_zero_rest_springs_stay_finite():
    # a 20-particle chain where particles 7 and 8 start on top of each other, plus r = 0 springs
    pos = np.array([[0.05 * k, 0, 0] for k in range(20)], dtype=float)
    pos[8] = pos[7]
    p = fx.Particles(capacity=20)
    p.add(pos=pos, mass=0.01, pinned=np.arange(20) == 0)
    chain = fx.Springs([(k, k + 1) for k in range(19)], rest=0.05, ks=20.0, kd=0.01)
    zero = fx.Springs([(0, 19), (3, 12)], rest=0.0, ks=1.0)
    sim = fx.Simulation(p, forces=[chain, zero, fx.Gravity()], dt=1 / 30)
    sim.run(1000 // sim.substeps + 1)
    state = sim.state()
    assert np.all(np.isfinite(state["pos"])) and np.all(np.isfinite(state["vel"]))


def test_t11_injected_nan_is_caught_by_the_sentinel():
    p = pool([[0, 0, 0], [1, 0, 0], [2, 0, 0]])
    sim = fx.Simulation(p, forces=[fx.Gravity(), fx.Springs([(0, 1), (1, 2)], rest=1.0, ks=10.0)], dt=1 / 30)
    sim.run(2)
    snap = sim.snapshot()
    snap.pools["particles"].columns["vel"][2, 1] = np.nan  # add() refuses NaN; a stored state can hold one
    sim.restore(snap)
    with pytest.raises(
        fx.NumericalError, match=r"frame 3: particle id 1 of pool 'particles' got a non-finite pos and vel"
    ) as caught:
        sim.step()
    error = caught.value  # what the message says, as attributes: the NaN spread from id 2 to id 1 by the spring
    assert (error.frame, error.particle, error.pool) == (3, 1, "particles") and error.count == 2
    state = sim.state()
    # the particle that went bad keeps its last finite values; the injected one never was finite
    assert np.all(np.isfinite(state["pos"][:2])) and np.all(np.isfinite(state["vel"][:2]))


def test_t11_sentinel_is_clear_again_once_the_state_is_finite():
    # the error does not stick: restore a finite state and the next steps run; only the step
    # that saw a NaN raises (the per-frame counter is reset when it is read)
    p = pool([[0, 0, 0], [1, 0, 0]])
    sim = fx.Simulation(p, forces=[fx.Gravity()], dt=1 / 30)
    sim.run(1)
    good = sim.snapshot()
    bad = sim.snapshot()
    bad.pools["particles"].columns["pos"][0, 0] = np.inf
    sim.restore(bad)
    with pytest.raises(
        fx.NumericalError, match=r"particle id 0 of pool 'particles' got a non-finite pos \(1 particles"
    ):
        sim.step()
    assert sim.flagged_count == 0  # the counter the kernels bump on a non-finite value was reset
    sim.restore(good)
    sim.run(3)
    assert np.all(np.isfinite(sim.state()["pos"]))
    assert sim.flagged_count == 0


BIG = float(np.finfo(np.float32 if PRECISION == "f32" else np.float64).max)


def test_t11_an_xpbd_particle_that_goes_non_finite_keeps_its_state_from_before_the_step():
    # XPBD moves positions in place before it commits: the sentinel must write the old state back
    p = pool([[0, 0, 0], [1, 0, 0], [2, 0, 0]], mass=0.1)
    sim = fx.Simulation(
        p,
        forces=[fx.Springs([(0, 1), (1, 2)], rest=1.0, ks=10.0)],
        integrator=fx.XPBD(),
        dt=1.0,
        substeps=1,
        allow_unstable=True,
    )
    snap = sim.snapshot()
    snap.pools["particles"].columns["pos"][2] = [0.9 * BIG, 0, 0]
    snap.pools["particles"].columns["vel"][2] = [0.9 * BIG, 0, 0]
    sim.restore(snap)
    with pytest.raises(
        fx.NumericalError,
        match=r"particle id 1 of pool 'particles' got a non-finite pos and vel "
        r"\(2 particles in all\)",
    ):
        sim.step()
    state = sim.state()  # both ends of the overflowing spring are as they were
    np.testing.assert_array_equal(state["pos"][1:], snap.pools["particles"].columns["pos"][1:])
    np.testing.assert_array_equal(state["vel"][1:], snap.pools["particles"].columns["vel"][1:])


def test_t11_finite_vectors_whose_sums_overflow_together_still_move():
    # the fast test sums position and velocity: 0.6 max + 0.6 max overflows though both are finite
    p = pool([[0, 0, 0], [0, 0, 0]])
    sim = fx.Simulation(p, forces=[], dt=1 / 30)
    snap = sim.snapshot()  # add() refuses magnitudes above 1e18; a stored state can hold them
    snap.pools["particles"].columns["pos"][1] = [0.6 * BIG, 0, 0]
    snap.pools["particles"].columns["vel"][1] = [0.6 * BIG, 0, 0]
    sim.restore(snap)
    sim.run(2)
    assert sim.state()["pos"][1, 0] == pytest.approx(0.6 * BIG * (1 + 2 / 30), rel=1e-5)
    assert sim.flagged_count == 0


def test_t11_a_flag_restored_from_a_snapshot_is_reported():
    # an interrupted step can leave a particle flagged; the frame after a restore looks at every flag
    p = pool([[0, 0, 0], [1, 0, 0], [2, 0, 0]], mass=0.1)
    sim = fx.Simulation(p, forces=[fx.Gravity()], dt=1 / 30)
    sim.run(1)
    snap = sim.snapshot()
    snap.pools["particles"].columns["alive"][1] = 1 | 2  # alive, with a pending position flag
    sim.restore(snap)
    with pytest.raises(fx.NumericalError, match=r"particle id 1 of pool 'particles' got a non-finite pos"):
        sim.step()
    sim.step()  # the flag was cleared with the report


# ------------------------------------------------------------------ T12: float32 limits


def test_t12_float32_stagnates_far_from_the_origin():
    # x0 = 1000 m, v h = 1e-5 m per step, below float32's spacing there (6.1e-5 m): float32 does not
    # move at all; float64 moves the exact 1000 x 1e-5 = 0.01 m
    p = pool([[1000.0, 0, 0]], vel=[[1e-5 * 60, 0, 0]])
    sim = fx.Simulation(p, forces=[], dt=1 / 60)
    sim.run(1000)
    moved = sim.state()["pos"][0, 0] - 1000.0
    if PRECISION == "f32":
        assert moved == 0.0
    else:
        assert moved == pytest.approx(0.01, rel=1e-7)  # 1000 roundings of ulp(1000) / 2 = 5.7e-14 each


@pytest.mark.parametrize(
    "integrator",
    [fx.Euler(), fx.SymplecticEuler(), fx.Midpoint(), fx.RK4(), fx.Exponential(), fx.XPBD()],
    ids=lambda i: i.name,
)
def test_every_integrator_runs_a_damped_fall(integrator):
    # gravity + linear drag from rest: v -> g tau (1 - e^(-t / tau)), tau = m / c = 0.5 s; 1 s at 30 fps
    p = pool([[0, 0, 0]], mass=0.5)
    sim = fx.Simulation(p, forces=[fx.Gravity(G), fx.Drag(1.0)], integrator=integrator, dt=1 / 30)
    sim.run(30)
    expected = G[1] * 0.5 * (1 - math.exp(-2.0))
    tolerance = 1e-5 if integrator.name == "exponential" else (0.05 if integrator.order == 1 else 1e-3)
    assert sim.state()["vel"][0, 1] == pytest.approx(expected, rel=tolerance)
