"""`fx bench strands --compare` (fx.bench.strand_accuracy): its reference pendulum is right and
converged, and hair's two strand solvers stay within measured distances of it. Each test asserts
a measured fact (no timings: speed is the bench's)."""

import numpy as np
import pytest

import fx
from effects import hair
from fx.bench import strand_accuracy as sa

EI = sa.spring_rigidity(hair.StrandParams().bend, sa.LENGTH / (sa.NODES - 1))


@pytest.fixture(scope="module")
def reference():
    """The 32-link reference tip path (within 0.4 mm RMS, 1 mm at most, of the 64-link one)."""
    return sa.pendulum_tips(32, EI)


def test_the_mapping_gives_4e_8_n_m2_for_hairs_bend_springs():
    assert EI == pytest.approx(3.99e-8, rel=1e-3)  # 4 kb L^3 (1 - cos 0.1)^2 / 0.04, kb = 2 N/m, L = 0.02 m
    assert sa.spring_rigidity(2.0, 0.02, 1e-3) == pytest.approx(2.0 * 0.02**3 * 1e-6 / 16, rel=1e-6)


def test_the_chains_tension_solve_agrees_with_lagranges_equations():
    rng = np.random.default_rng(1)
    for links in (1, 2, 5, 40):
        chain = sa.Chain(links, 30 * EI, tip_mass=0.7, drag=3.0)
        y = np.concatenate([rng.normal(size=links), 5.0 * rng.normal(size=links)])
        dense = chain.lagrange_rate(y)
        assert np.abs(chain.rate(y) - dense).max() < 1e-12 * np.abs(dense).max()  # measured 3e-14 at most


def test_the_reference_conserves_energy_without_drag_and_loses_it_with():
    free = sa.Chain(16, EI, drag=0.0)
    released = sa.GRAVITY * sa.DENSITY * sa.LENGTH * sa.LENGTH / 2  # J: the weight falling l / 2
    drift = [np.abs(free.energy(free.run(frames=15, substeps=k))).max() / released for k in (30, 60)]
    assert drift[0] < 2e-6  # of the energy released (it starts at 0 J); measured 4.8e-7
    assert drift[1] < drift[0] / 10  # RK4's fourth order: measured 14x smaller at h / 2
    damped = sa.Chain(16, EI)
    assert np.all(np.diff(damped.energy(damped.run(frames=15))) < 0.0)


def test_the_reference_converges_at_second_order_in_links_and_in_its_step(reference):
    finest = sa.pendulum_tips(64, EI)
    coarse = sa.pendulum_tips(16, EI)
    near = sa.tip_error(reference, finest)
    assert near[0] < 0.6 and near[1] < 1.5  # mm, 32 vs 64 links; measured 0.42 and 1.0 (64 vs 128: 0.12, 0.33)
    assert sa.tip_error(coarse, finest)[0] > 3.0 * near[0]  # measured 4.3x (second order: 5x)
    halved = sa.pendulum_tips(16, EI, substeps=2 * sa.Chain(16, EI).substeps())
    assert sa.tip_error(coarse, halved)[1] < 1e-3  # mm, measured 1.4e-5: the step is far below what the path asks


def test_the_springs_stretch_and_follow_the_reference_within_measured_bounds(reference):
    fx.init()
    sim, pool, segment = sa.spring_simulation(14, 1)
    tips, stretch = sa.trajectory(sim, pool, 14, segment)
    assert 1e-3 < stretch < 1e-2  # measured 4.9e-3
    rms, worst = sa.tip_error(tips, reference)
    assert rms < 10.0 and worst < 26.0  # mm; measured 7.7 and 20.7 (mostly the 13 segments')
    # against rigid 13-link chains of equal node masses, nearest at the mapped EI
    own = {f: sa.tip_error(tips, sa.pendulum_tips(13, f * EI, tip_mass=1.0))[0] for f in (0.0, 1.0, 4.0)}
    assert own[1.0] < 1.5  # mm; measured 1.0
    assert own[1.0] < own[0.0] and own[1.0] < own[4.0]  # measured 2.6 and 2.8


def test_follow_the_leader_keeps_lengths_and_stays_within_measured_bounds(reference):
    fx.init()
    for nodes, bound in ((14, 30.0), (24, 45.0)):
        sim, pool, segment = sa.ftl_simulation(nodes, 1, EI)
        tips, stretch = sa.trajectory(sim, pool, nodes, segment)
        assert stretch <= 1e-5  # measured 7e-7 and 1.3e-6 (float32)
        rms, _ = sa.tip_error(tips, reference)
        assert rms < bound  # mm; measured 22.6 and 34.3 at s = 0.9


def test_follow_the_leader_at_full_velocity_correction_nears_the_reference_at_a_fine_substep(reference):
    fx.init()
    sim, pool, segment = sa.ftl_simulation(24, 1, EI, correction=1.0, max_step=1.0 / 3840.0)
    tips, _ = sa.trajectory(sim, pool, 24, segment)
    rms, worst = sa.tip_error(tips, reference)
    assert rms < 9.0 and worst < 20.0  # mm; measured 6.1 and 13.0 (34.8 and 64.3 at its default 1/240 s)
