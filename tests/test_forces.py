"""Every force against its formula on hand-picked states, with its sign conventions.

The engine's numbers come from sim.net_forces(): the net force in N (m a for acceleration-type forces).
Expected values are worked out by hand from the formula in each force's docstring.
"""

import math

import numpy as np
import pytest
from helpers import net_forces, pool

import fx

F32 = dict(rtol=1e-6, atol=1e-6)


def test_gravity_is_mass_times_g():
    f = net_forces([fx.Gravity((0, -9.81, 0))], pos=[[0, 0, 0], [1, 0, 0]], mass=[1.0, 3.0])
    np.testing.assert_allclose(f, [[0, -9.81, 0], [0, -29.43, 0]], **F32)


def test_constant_force_and_constant_acceleration():
    f = net_forces([fx.Constant(force=(1, 2, 3))], pos=[[0, 0, 0]], mass=2.0)
    np.testing.assert_allclose(f, [[1, 2, 3]], **F32)
    f = net_forces([fx.Constant(accel=(1, 2, 3))], pos=[[0, 0, 0]], mass=2.0)
    np.testing.assert_allclose(f, [[2, 4, 6]], **F32)


def test_linear_drag_opposes_velocity():
    # f = -c v = -0.5 * (2, 0, -4)
    f = net_forces([fx.Drag(0.5)], pos=[[0, 0, 0]], vel=[[2, 0, -4]])
    np.testing.assert_allclose(f, [[-1, 0, 2]], **F32)


def test_quadratic_drag():
    # v = (3, 4, 0), |v| = 5: f = -c v - c2 |v| v = -(0.1 + 0.2 * 5) * v = -1.1 * (3, 4, 0)
    f = net_forces([fx.Drag(0.1, quadratic=0.2)], pos=[[0, 0, 0]], vel=[[3, 4, 0]])
    np.testing.assert_allclose(f, [[-3.3, -4.4, 0]], **F32)


def test_wind_pulls_toward_air_velocity():
    # a = k (w - v) = 2 * ((5, 0, 0) - (1, 1, 0)) = (8, -2, 0); m = 0.5 -> f = (4, -1, 0)
    f = net_forces([fx.Wind((5, 0, 0), coupling=2.0)], pos=[[0, 0, 0]], vel=[[1, 1, 0]], mass=0.5)
    np.testing.assert_allclose(f, [[4, -1, 0]], **F32)


def test_a_per_particle_wind_is_exact_under_exponential_for_each_particle():
    # k_i = k s_i: s = 1, 0.25, 0 (clamped from -1) and 1 (clamped from 3); with gravity the
    # exact flight is Flight.fly's closed form with each particle's own k (none: free fall)
    p = fx.Particles(4, columns=["coupling"])
    v0 = np.array([[0.0, 0.0, 0.0], [1.0, 2.0, 0.0], [0.0, 1.0, 0.0], [-1.0, -9.0, 0.5]])
    p.add(pos=np.zeros((4, 3)), vel=v0, coupling=np.array([1.0, 0.25, -1.0, 3.0]))
    wind = fx.Wind((3.0, 0.0, 0.0), coupling=2.0, per_particle=p)
    gravity = (0.0, -9.81, 0.0)
    sim = fx.Simulation(p, forces=[fx.Gravity(gravity), wind], integrator=fx.Exponential(), dt=0.5, substeps=1)
    sim.run(4)  # 2 s in steps far beyond explicit methods' 2 / k
    flight = fx.Flight(gravity, 2.0, (3.0, 0.0, 0.0))
    t = np.full(4, 2.0)
    x, v = flight.fly(np.zeros((4, 3)), v0, t, coupling=np.array([2.0, 0.5, 1.0, 2.0]))
    x[2], v[2] = v0[2] * 2.0 + 0.5 * np.array(gravity) * 4.0, v0[2] + np.array(gravity) * 2.0  # free fall
    state = sim.state()
    np.testing.assert_allclose(state["pos"], x, rtol=1e-5, atol=1e-4)
    np.testing.assert_allclose(state["vel"], v, rtol=1e-5, atol=1e-4)
    assert wind.rates(p) == fx.Rates(0.0, 2.0)  # the bound: the largest k


def test_wind_gusts_follow_their_signal_over_time():
    # w(t) = w0 (1 + gust n(t)), n(t) = (sin(2 pi f t) + 0.5 sin(2.37 * 2 pi f t + 1.3)) / 1.5
    wind = fx.Wind((2, 0, 0), coupling=1.0, gust=0.5, gust_frequency=0.25)
    p = pool([[0, 0, 0]], pinned=True)  # pinned at rest: the state stays put while time passes
    sim = fx.Simulation(p, forces=[wind], dt=0.3)
    seen = []
    for _ in range(6):
        t = sim.time
        phase = 2 * math.pi * 0.25 * t
        n = (math.sin(phase) + 0.5 * math.sin(2.37 * phase + 1.3)) / 1.5
        seen.append((sim.net_forces()[0, 0], 2 * (1 + 0.5 * n)))
        sim.step()
    got, expected = np.array(seen).T
    np.testing.assert_allclose(got, expected, **F32)
    assert np.ptp(got) > 0.25  # it really gusts


def test_vortex_velocity_is_rigid_rotation():
    # u = W a x (x - c), a = +y, W = 2, c = (1, 0, 0); at x = (2, 0, 0): u = 2 * (0,1,0) x (1,0,0) = (0, 0, -2)
    vortex = fx.Vortex(center=(1, 0, 0), axis=(0, 3, 0), angular_velocity=2.0, coupling=4.0)
    f = net_forces([vortex], pos=[[2, 0, 0]], vel=[[0, 0, 1]])
    np.testing.assert_allclose(f, [[0, 0, 4 * (-2 - 1)]], **F32)


def test_curl_noise_is_divergence_free_with_the_stated_rms_speed():
    noise = fx.CurlNoise(amplitude=1.5, scale=2.0, coupling=1.0, modes=16, seed=3)
    rng = np.random.default_rng(0)
    centres = rng.uniform(-5, 5, size=(400, 3))
    u = net_forces([noise], pos=centres)  # rate 1, m 1, v 0: f = u(x)
    rms = math.sqrt(np.mean(np.sum(u**2, axis=1)))
    assert rms == pytest.approx(1.5, rel=0.15)

    # central differences of each component along its own axis; div u = 0 up to O(e^2) and f32
    e = 1e-2
    div = np.zeros(len(centres))
    for axis in range(3):
        step = np.zeros(3)
        step[axis] = e
        plus = net_forces([noise], pos=centres + step)[:, axis]
        minus = net_forces([noise], pos=centres - step)[:, axis]
        div += (plus - minus) / (2 * e)
    gradient_scale = 1.5 * 2 * math.pi / 2.0  # |u| / eddy size
    assert np.max(np.abs(div)) < 2e-3 * gradient_scale


def test_curl_noise_depends_only_on_its_seed():
    at = [[0.3, -1.2, 2.5], [4.0, 0.1, -0.7]]
    a = net_forces([fx.CurlNoise(seed=1)], pos=at)
    b = net_forces([fx.CurlNoise(seed=1)], pos=at)
    c = net_forces([fx.CurlNoise(seed=2)], pos=at)
    np.testing.assert_array_equal(a, b)
    assert np.max(np.abs(a - c)) > 1e-3


def test_plane_wall_pushes_out_only_when_inside():
    # d = (x - p) . n = -0.01 m, v . n = -1 m/s: f = (-k d - c v.n) n = (100 * 0.01 + 2 * 1) n = 3 n
    wall = fx.PlaneWall(point=(0, 1, 0), normal=(0, 1, 0), stiffness=100.0, damping=2.0)
    f = net_forces([wall], pos=[[0, 0.99, 0], [0, 1.5, 0]], vel=[[0, -1, 0], [0, -1, 0]])
    np.testing.assert_allclose(f, [[0, 3, 0], [0, 0, 0]], **F32)


def test_sphere_penalty_outside_and_inside():
    # outside mode: x at distance 0.5 from c, R = 1 -> d = -0.5, n = +x: f = 10 * 0.5 n = (5, 0, 0)
    ball = fx.SpherePenalty(center=(0, 0, 0), radius=1.0, stiffness=10.0)
    f = net_forces([ball], pos=[[0.5, 0, 0], [2, 0, 0]])
    np.testing.assert_allclose(f, [[5, 0, 0], [0, 0, 0]], **F32)
    # inside mode: x at distance 3 from c, R = 2 -> d = -1, n = -x: f = 10 * 1 * n = (-10, 0, 0)
    shell = fx.SpherePenalty(center=(0, 0, 0), radius=2.0, stiffness=10.0, inside=True)
    f = net_forces([shell], pos=[[3, 0, 0], [1, 0, 0]])
    np.testing.assert_allclose(f, [[-10, 0, 0], [0, 0, 0]], **F32)


def test_sphere_penalty_at_its_centre_is_finite():
    f = net_forces([fx.SpherePenalty(radius=1.0, stiffness=10.0)], pos=[[0, 0, 0]])
    np.testing.assert_allclose(f, [[0, 10, 0]], **F32)


def test_attractor_pulls_toward_its_centre():
    # r = c - x = (-3, 4, 0), |r|^2 = 25, eps = 0: a = G r / 125; with eps = 1e-3 the change is < 1e-7
    attractor = fx.Attractor(center=(0, 4, 0), strength=250.0, softening=1e-3)
    f = net_forces([attractor], pos=[[3, 0, 0]])
    np.testing.assert_allclose(f, [[-6, 8, 0]], rtol=1e-5)
    repeller = fx.Attractor(center=(0, 4, 0), strength=-250.0, softening=1e-3)
    np.testing.assert_allclose(net_forces([repeller], pos=[[3, 0, 0]]), [[6, -8, 0]], rtol=1e-5)


def test_stretched_spring_pulls_ends_together_compressed_pushes_apart():
    stretched = net_forces([fx.Springs([(0, 1)], rest=1.0, ks=3.0)], pos=[[0, 0, 0], [0, 2, 0]])
    np.testing.assert_allclose(stretched, [[0, 3, 0], [0, -3, 0]], **F32)
    compressed = net_forces([fx.Springs([(0, 1)], rest=1.0, ks=3.0)], pos=[[0, 0, 0], [0, 0.5, 0]])
    np.testing.assert_allclose(compressed, [[0, -1.5, 0], [0, 1.5, 0]], **F32)


def test_spring_dashpot_acts_along_the_spring_only():
    # d = (-1, 0, 0); dv = v0 - v1 = (-2, 5, 0): dv . d = 2, f0 = -kd 2 d = (2 kd, 0, 0) with kd = 0.5
    springs = fx.Springs([(0, 1)], rest=1.0, ks=7.0, kd=0.5)
    f = net_forces([springs], pos=[[0, 0, 0], [1, 0, 0]], vel=[[-1, 5, 0], [1, 0, 0]])
    np.testing.assert_allclose(f, [[1, 0, 0], [-1, 0, 0]], **F32)


def test_zero_rest_length_spring_is_minus_k_dx():
    springs = fx.Springs([(0, 1)], rest=0.0, ks=2.0)
    f = net_forces([springs], pos=[[1, 2, 3], [0, 0, 0]])
    np.testing.assert_allclose(f, [[-2, -4, -6], [2, 4, 6]], **F32)


def test_coincident_spring_ends_give_zero_force_not_nan():
    springs = fx.Springs([(0, 1), (2, 3)], rest=[1.0, 0.0], ks=5.0, kd=1.0)
    f = net_forces([springs], pos=[[1, 1, 1]] * 4, vel=[[0, 1, 0], [0, 0, 0], [1, 0, 0], [0, 0, 0]])
    np.testing.assert_array_equal(f, np.zeros((4, 3)))


def test_per_spring_parameters():
    springs = fx.Springs([(0, 1), (1, 2)], rest=[1.0, 2.0], ks=[1.0, 10.0])
    f = net_forces([springs], pos=[[0, 0, 0], [3, 0, 0], [6, 0, 0]])
    # spring 0: stretch 2, pulls 0 toward +x by 2; spring 1: stretch 1, ks 10 pulls 1 toward +x by 10
    np.testing.assert_allclose(f, [[2, 0, 0], [-2 + 10, 0, 0], [-10, 0, 0]], **F32)


def test_forces_add_up():
    forces = [fx.Gravity((0, -10, 0)), fx.Drag(1.0), fx.Constant(force=(1, 0, 0))]
    f = net_forces(forces, pos=[[0, 0, 0]], vel=[[0, -2, 0]], mass=2.0)
    np.testing.assert_allclose(f, [[1, -20 + 2, 0]], **F32)


def test_reported_rates_follow_each_formula():
    p = pool([[0, 0, 0], [1, 0, 0]], vel=[[3, 4, 0], [0, 0, 0]], mass=[0.5, 2.0])
    assert fx.Drag(1.0, quadratic=0.1).rates(p).gamma == pytest.approx((1.0 + 2 * 0.1 * 5.0) / 0.5)
    assert fx.Wind((1, 0, 0), coupling=3.0).rates(p) == fx.Rates(0.0, 3.0)
    wall = fx.PlaneWall(stiffness=200.0, damping=1.0).rates(p)
    assert (wall.omega, wall.gamma) == pytest.approx((math.sqrt(200.0 / 0.5), 1.0 / 0.5))
    assert fx.Vortex(angular_velocity=4.0, coupling=2.0).rates(p).omega == pytest.approx(math.sqrt(8.0))
    assert fx.Gravity().rates(p) == fx.Rates()
    combined = fx.Rates(3.0, 1.0) + fx.Rates(4.0, 2.0)
    assert (combined.omega, combined.gamma) == (5.0, 3.0)  # stiffnesses (omega^2) and damping rates add


def test_spring_gershgorin_bound_covers_the_true_largest_frequency():
    # a random network at rest length with pinned nodes and unequal masses: the linearised
    # stiffness is K = sum_s ks d d^T per spring; omega_max^2 = the largest eigenvalue of M^-1 K
    rng = np.random.default_rng(2)
    n = 30
    pos = rng.normal(size=(n, 3))
    pairs = sorted({tuple(sorted(rng.choice(n, 2, replace=False))) for _ in range(80)})
    ks = rng.uniform(1, 20, len(pairs))
    mass = rng.uniform(0.1, 3, n)
    pinned = np.arange(n) < 4
    p = fx.Particles(capacity=n)
    p.add(pos=pos, mass=mass, pinned=pinned)
    rest = [np.linalg.norm(pos[i] - pos[j]) for i, j in pairs]
    springs = fx.Springs(pairs, rest=rest, ks=ks, kd=0.0)
    bound = springs.rates(p).omega
    stiffness = np.zeros((3 * n, 3 * n))
    for (i, j), k in zip(pairs, ks):
        d = (pos[i] - pos[j]) / np.linalg.norm(pos[i] - pos[j])
        block = k * np.outer(d, d)
        for a, b, sign in ((i, i, 1), (j, j, 1), (i, j, -1), (j, i, -1)):
            stiffness[3 * a : 3 * a + 3, 3 * b : 3 * b + 3] += sign * block
    free = np.repeat(~pinned, 3)
    inv_sqrt_m = 1 / np.sqrt(np.repeat(mass, 3)[free])
    reduced = stiffness[np.ix_(free, free)] * inv_sqrt_m[:, None] * inv_sqrt_m[None, :]
    exact = math.sqrt(np.linalg.eigvalsh(reduced).max())
    assert exact <= bound <= 3 * exact  # safe, and not uselessly loose


# ------------------------------------------------------------------ the rates contract


def test_a_force_without_rates_fails_when_its_class_is_defined():
    import taichi as ti

    with pytest.raises(TypeError, match=r"^Buoyancy does not implement rates\(self, particles\) -> Rates; add it"):

        class Buoyancy(fx.forces.Force):
            @ti.func
            def accel(self, p, i, x, v, t):
                return ti.Vector([0.0, 1.0, 0.0])


def test_a_force_with_both_hooks_or_none_fails_when_its_class_is_defined():
    import taichi as ti

    with pytest.raises(TypeError, match=r"^Both defines both accel\(\) and force\(\); keep one hook"):

        class Both(fx.forces.Force):
            @ti.func
            def accel(self, p, i, x, v, t):
                return ti.Vector([0.0, 1.0, 0.0])

            @ti.func
            def force(self, p, i, x, v, t):
                return ti.Vector([0.0, 1.0, 0.0])

            def rates(self, particles):
                return fx.Rates()

    with pytest.raises(TypeError, match=r"^Neither has no hook; add accel"):

        class Neither(fx.forces.Force):
            def rates(self, particles):
                return fx.Rates()


def test_an_abstract_base_opts_out_and_its_concrete_subclasses_are_checked():
    import taichi as ti

    class Pull(fx.forces.Force):  # an intermediate base: no rates of its own
        abstract = True

        @ti.func
        def accel(self, p, i, x, v, t):
            return ti.Vector([1.0, 0.0, 0.0])

    with pytest.raises(TypeError, match=r"^Sideways does not implement rates"):

        class Sideways(Pull):
            pass

    class Steady(Pull):
        def rates(self, particles):
            return fx.Rates()

    np.testing.assert_allclose(net_forces([Steady()], pos=[[0, 0, 0]], mass=2.0), [[2, 0, 0]], **F32)


def test_every_exported_force_reports_its_rates_explicitly():
    p = pool([[0, 0, 0]])
    for force in (fx.Gravity(), fx.Constant(force=(1, 0, 0)), fx.Constant(accel=(1, 0, 0))):
        assert type(force).rates is not fx.forces.Force.rates
        assert force.rates(p) == fx.Rates()


# ------------------------------------------------------------------ rates computed on the device


def random_pool(seed=3, capacity=200):
    """A pool with unequal masses and speeds, pinned particles and retired slots among the live ones."""
    rng = np.random.default_rng(seed)
    p = fx.Particles(capacity=capacity)
    n = capacity - 10
    ids = p.add(
        pos=rng.normal(size=(n, 3)),
        vel=rng.normal(size=(n, 3)) * rng.uniform(0.1, 30, (n, 1)),
        mass=rng.uniform(0.01, 3.0, n),
        pinned=rng.uniform(size=n) < 0.1,
    )
    p.retire(ids[rng.uniform(size=n) < 0.2])
    return p


def host_maxima(p):
    """The rates' reductions as they were computed before, on a host copy of the pool."""
    core = p.core_arrays()
    live = core["alive"] != 0
    return float(core["inv_mass"][live].max()), float(np.linalg.norm(core["vel"][live], axis=1).max())


def test_device_maxima_equal_the_host_reductions_bit_for_bit():
    p = random_pool()
    inv_m, speed = p.rate_maxima()
    assert (inv_m, speed) == host_maxima(p)
    assert fx.forces.base.max_inv_mass(p) == inv_m and fx.forces.base.max_speed(p) == speed
    empty = fx.Particles(capacity=4)
    assert empty.rate_maxima() == (0.0, 0.0)


def host_spring_rates(springs, p):
    """Springs' Gershgorin rates as they were computed before, on a host copy of the pool."""
    core = p.core_arrays()
    inv_m, alive, ids = core["inv_mass"], core["alive"].astype(bool), core["id"]
    a, b = springs.slot_pairs[:, 0], springs.slot_pairs[:, 1]
    active = alive[a] & alive[b] & (ids[a] == springs.pairs[:, 0]) & (ids[b] == springs.pairs[:, 1])
    a, b = a[active], b[active]
    ks, kd = springs.ks[active], springs.kd[active]
    row_ks, row_kd = np.zeros(p.capacity), np.zeros(p.capacity)
    for end, other in ((a, b), (b, a)):
        weight = 1.0 + (inv_m[other] > 0)
        np.add.at(row_ks, end, weight * ks)
        np.add.at(row_kd, end, weight * kd)
    return fx.Rates(omega=math.sqrt(float(np.max(inv_m * row_ks))), gamma=float(np.max(inv_m * row_kd)))


def test_device_spring_rates_equal_the_host_sums_bit_for_bit():
    rng = np.random.default_rng(4)
    p = fx.Particles(capacity=120)
    ids = p.add(pos=rng.normal(size=(120, 3)), mass=rng.uniform(0.01, 2.0, 120), pinned=rng.uniform(size=120) < 0.15)
    pairs = rng.choice(ids, (400, 2))
    pairs = pairs[pairs[:, 0] != pairs[:, 1]]  # repeated pairs and hubs: long rows, both ends in any order
    springs = fx.Springs(pairs, rest=0.1, ks=rng.uniform(0.1, 1e4, len(pairs)), kd=rng.uniform(0, 3, len(pairs)))
    springs.bind(p)
    assert springs.rates(p) == host_spring_rates(springs, p)
    p.retire(ids[::7])  # springs to retired particles go slack and leave the sums
    assert springs.rates(p) == host_spring_rates(springs, p)


# ------------------------------------------------------------------ the moving sphere


def test_moving_sphere_pushes_out_along_the_normal_of_its_current_centre():
    # c0 = (0, 0, 0) at t0 = -0.5 s, u = (2, 0, 0) m/s: at t = 0 the centre is (1, 0, 0).
    # x = (1, 0.5, 0): |x - c| = 0.5, R = 1 -> d = -0.5, n = +y; v - u = (-2, -1, 0), (v - u) . n = -1
    # f = (-k d - c (v - u) . n) n = (10 * 0.5 + 3 * 1) n = (0, 8, 0). x = (3, 0, 0) is outside.
    sphere = fx.MovingSphere(1.0, stiffness=10.0, damping=3.0, velocity=(2, 0, 0), start_time=-0.5)
    f = net_forces([sphere], pos=[[1, 0.5, 0], [3, 0, 0], [1, 0, 0]], vel=[[0, -1, 0], [0, -1, 0], [0, 0, 0]])
    np.testing.assert_allclose(f, [[0, 8, 0], [0, 0, 0], [0, 0, 0]], **F32)  # at the centre itself: none
    sphere.move(center=(3, 0, 0), velocity=(0, 0, 0), start_time=0.0)  # no rebuild: the same kernel sees it
    sim = fx.Simulation(pool([[3, 0.5, 0]]), forces=[sphere])
    np.testing.assert_allclose(sim.net_forces(), [[0, 5, 0]], **F32)
    p = pool([[0, 0, 0]], mass=0.5)
    assert sphere.rates(p) == fx.Rates(omega=math.sqrt(10.0 / 0.5), gamma=3.0 / 0.5)
    with pytest.raises(fx.ParameterError, match=r"radius=0.0 is out of range"):
        fx.MovingSphere(0.0)


def test_a_hook_that_does_not_read_its_values_through_p_fails_when_its_class_is_defined():
    import taichi as ti

    with pytest.raises(TypeError, match=r"^Lift.accel takes \['self', 'i', 'x', 'v', 't'\]; write accel\(self, p,"):

        class Lift(fx.forces.Force):
            @ti.func
            def accel(self, i, x, v, t):
                return ti.Vector([0.0, 1.0, 0.0])

            def rates(self, particles):
                return fx.Rates()
