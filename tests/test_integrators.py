"""Integrators on the real kernels: closed forms of their discrete updates, masses, pins, Newton III."""

import numpy as np
import pytest
from helpers import pool, unstable_simulation

import fx

G = np.array([0.0, -9.81, 0.0])
X0 = np.array([1.0, 2.0, -0.5])
V0 = np.array([3.0, 4.0, 0.25])


@pytest.mark.parametrize(
    "integrator, position_steps",
    [
        # explicit Euler moves x with the old v: x_n = x0 + n h v0 + g h^2 n (n - 1) / 2
        (fx.Euler(), lambda n: n * (n - 1) / 2),
        # symplectic Euler moves x with the new v: x_n = x0 + n h v0 + g h^2 n (n + 1) / 2
        (fx.SymplecticEuler(), lambda n: n * (n + 1) / 2),
    ],
    ids=["euler", "symplectic_euler"],
)
def test_free_fall_matches_the_discrete_closed_form(integrator, position_steps):
    h, n = 1.0 / 30.0, 45
    p = pool([X0], vel=[V0])
    sim = fx.Simulation(p, forces=[fx.Gravity(G)], integrator=integrator, dt=h)
    sim.run(n)
    state = sim.state()
    np.testing.assert_allclose(state["vel"][0], V0 + n * h * G, rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(state["pos"][0], X0 + n * h * V0 + G * h**2 * position_steps(n), rtol=1e-5, atol=1e-5)
    assert sim.time == pytest.approx(n * h)


def test_substeps_split_each_step_evenly():
    # 10 steps of dt = 0.1 with 4 substeps = 40 symplectic steps of 0.025
    p = pool([X0], vel=[V0])
    sim = fx.Simulation(p, forces=[fx.Gravity(G)], integrator=fx.SymplecticEuler(), dt=0.1, substeps=4)
    sim.run(10)
    h, n = 0.025, 40
    np.testing.assert_allclose(sim.state()["pos"][0], X0 + n * h * V0 + G * h**2 * n * (n + 1) / 2, rtol=1e-5)
    assert sim.time == pytest.approx(1.0)


def test_acceleration_is_force_over_mass():
    # the same 6 N force on 1 kg and 4 kg: one Euler step of 0.5 s gives dv = h F / m = 3 and 0.75 m/s
    p = pool([[0, 0, 0], [1, 0, 0]], mass=[1.0, 4.0])
    sim = fx.Simulation(p, forces=[fx.Constant(force=(6, 0, 0))], integrator=fx.Euler(), dt=0.5)
    sim.step()
    np.testing.assert_allclose(sim.state()["vel"][:, 0], [3.0, 0.75], rtol=1e-6)


def test_pinned_particles_stay_put_while_the_rest_moves():
    # a hanging chain of 5: the top is pinned, gravity and springs act on everyone
    pos = [[0, -0.1 * k, 0] for k in range(5)]
    p = fx.Particles(capacity=5)
    p.add(pos=pos, mass=0.01, pinned=[True, False, False, False, False])
    chain = fx.Springs([(k, k + 1) for k in range(4)], rest=0.1, ks=50.0, kd=0.01)
    sim = fx.Simulation(p, forces=[fx.Gravity(), chain, fx.Drag(0.001)], dt=1 / 30, substeps=20)
    sim.run(30)
    state = sim.state()
    np.testing.assert_array_equal(state["pos"][0], [0, 0, 0])
    np.testing.assert_array_equal(state["vel"][0], [0, 0, 0])
    assert state["pos"][4, 1] < -0.4 - 1e-3  # the tip sags under gravity
    assert state["pinned"].tolist() == [True, False, False, False, False]


def test_pinned_particle_moves_at_its_own_velocity():
    p = pool([[0, 0, 0]], vel=[[1, 0, 0]], pinned=True)
    sim = fx.Simulation(p, forces=[fx.Gravity(), fx.Drag(5.0)], integrator=fx.Euler(), dt=0.25)
    sim.run(4)
    np.testing.assert_allclose(sim.state()["pos"], [[1, 0, 0]], rtol=1e-6)
    np.testing.assert_allclose(sim.state()["vel"], [[1, 0, 0]], rtol=1e-6)


def test_springs_add_no_net_force():
    # a random network of 200 springs over 60 particles with dashpots and random velocities
    rng = np.random.default_rng(7)
    n = 60
    pairs = set()
    while len(pairs) < 200:
        i, j = rng.choice(n, size=2, replace=False)
        pairs.add((min(i, j), max(i, j)))
    pairs = sorted(pairs)
    p = pool(rng.normal(size=(n, 3)), vel=rng.normal(size=(n, 3)), mass=rng.uniform(0.5, 2.0, n))
    springs = fx.Springs(pairs, rest=rng.uniform(0.2, 1.5, len(pairs)), ks=rng.uniform(1, 10, len(pairs)), kd=0.3)
    sim = fx.Simulation(p, forces=[springs])
    f = sim.net_forces()
    scale = np.abs(f).max()
    assert scale > 1.0
    np.testing.assert_allclose(f.sum(axis=0), 0.0, atol=1e-5 * scale * len(pairs) ** 0.5)
    # and momentum is conserved by a step: sum m v stays 0-change within f32
    before = (sim.state()["mass"][:, None] * sim.state()["vel"]).sum(axis=0)
    sim.run(5)
    after = (sim.state()["mass"][:, None] * sim.state()["vel"]).sum(axis=0)
    np.testing.assert_allclose(after, before, atol=1e-4)


def test_spring_ends_get_exactly_opposite_forces():
    p = pool([[0.1, 0.2, 0.3], [1.7, -0.4, 2.2]], vel=[[0.3, 0, 1], [-2, 0.5, 0]])
    f = fx.Simulation(p, forces=[fx.Springs([(0, 1)], rest=0.7, ks=13.0, kd=0.9)]).net_forces()
    np.testing.assert_array_equal(f[0], -f[1])


def _damped_pendulum(integrator, substeps):
    """A damped spring pendulum under gravity after 1 s: the free end's position."""
    p = pool([[0, 1, 0], [1, 1, 0]], vel=[[0, 0, 0], [0, 0, 1]], pinned=[True, False])
    forces = [fx.Gravity(), fx.Springs([(0, 1)], rest=1.0, ks=40.0, kd=2.0)]
    if integrator.needs_damping:
        # Euler and Midpoint are stable here only thanks to the dashpot, which the automatic bound
        # does not count on (forces report an upper bound on damping); 10 substeps are inside it
        return _run(unstable_simulation(p, forces=forces, integrator=integrator, dt=0.01, substeps=10))
    sim = fx.Simulation(p, forces=forces, integrator=integrator, dt=0.01, substeps=substeps)
    return _run(sim)


def _run(sim):
    sim.run(100)
    return sim.state()["pos"][1]


@pytest.fixture(scope="module")
def pendulum_reference():
    return _damped_pendulum(fx.RK4(), 4)  # h = 2.5e-3 s: RK4 error ~1e-7 m


@pytest.mark.parametrize(
    "integrator", [fx.Euler(), fx.SymplecticEuler(), fx.Midpoint(), fx.RK4(), fx.XPBD()], ids=lambda i: i.name
)
def test_integrators_are_interchangeable_on_one_scene(integrator, pendulum_reference):
    # every method, with its own automatic substeps, lands near the fine RK4 answer
    reference = pendulum_reference
    got = _damped_pendulum(integrator, "auto")
    assert np.all(np.isfinite(got))
    np.testing.assert_allclose(got, reference, atol=0.05)


def test_particles_retire_when_their_life_runs_out():
    p = fx.Particles(capacity=2)
    p.add(pos=[[0, 0, 0], [1, 0, 0]], life=[1.0, float("inf")])
    sim = fx.Simulation(p, forces=[fx.Gravity()], dt=0.25)
    sim.run(3)
    assert sim.state()["id"].tolist() == [0, 1]
    np.testing.assert_allclose(sim.state()["age"], [0.75, 0.75])
    sim.step()
    assert sim.state()["id"].tolist() == [1]
    # the freed slot is reused, with a new id
    assert p.add(pos=[[5, 5, 5]]).tolist() == [2]
    assert sim.state()["id"].tolist() == [1, 2]


@pytest.mark.parametrize("fps", [24, 30, 60, 100])
def test_a_one_second_life_lasts_exactly_one_second_of_steps(fps):
    # 1/fps is not exact in binary, and the float32 sum of fps x (1/fps) can fall short of 1
    p = fx.Particles(capacity=1)
    p.add(pos=[[0, 0, 0]], life=1.0)
    sim = fx.Simulation(p, forces=[fx.Gravity()], dt=1.0 / fps)
    sim.run(fps - 1)
    assert p.count == 1
    sim.step()
    assert p.count == 0


def test_springs_to_a_retired_particle_go_slack_and_never_grab_its_successor():
    p = fx.Particles(capacity=2)
    p.add(pos=[[0, 0, 0], [1, 0, 0]], life=[float("inf"), 0.1])
    sim = fx.Simulation(p, forces=[fx.Springs([(0, 1)], rest=0.5, ks=10.0)], dt=0.1)
    sim.step()
    assert sim.state()["id"].tolist() == [0]
    np.testing.assert_array_equal(sim.net_forces(), [[0, 0, 0]])
    p.add(pos=[[0, 3, 0]])  # reuses id 1's slot as id 2
    np.testing.assert_array_equal(sim.net_forces(), [[0, 0, 0], [0, 0, 0]])
    assert sim.stability().omega == 0.0


def test_fresh_makes_a_new_unbound_integrator_with_every_setting():
    from fx.integrators import INTEGRATORS, ExplicitRK

    # Heun's method as a custom tableau: k2 at y + h k1, y' = y + h (k1 + k2) / 2
    heun = ExplicitRK(a=(1.0,), b=(0.5, 0.5), c=(0.0, 1.0))
    originals = [heun, fx.XPBD(iterations=7)] + [cls() for cls in INTEGRATORS.values()]
    for integrator in originals[:2]:  # bound: they hold stage buffers
        fx.Simulation(pool([X0], vel=[V0]), forces=[fx.Gravity(G)], integrator=integrator, dt=0.01, substeps=4)
    for integrator in originals:
        copy = integrator.fresh()
        assert type(copy) is type(integrator) and copy is not integrator
        assert copy.settings() == integrator.settings() and repr(copy) == repr(integrator)
        assert not hasattr(copy, "stage_x") and not hasattr(copy, "prev_x")  # no buffers of another simulation
    assert heun.fresh().settings() == {"a": (1.0,), "b": (0.5, 0.5), "c": (0.0, 1.0)}
    assert fx.XPBD(iterations=7).fresh().iterations == 7
    # the copy steps exactly as the original does
    runs = []
    for integrator in (heun, heun.fresh()):
        sim = fx.Simulation(
            pool([X0], vel=[V0]), forces=[fx.Gravity(G), fx.Drag(0.3)], integrator=integrator, dt=0.01, substeps=4
        )
        sim.run(10)
        runs.append(sim.state()["pos"])
    np.testing.assert_array_equal(runs[0], runs[1])
