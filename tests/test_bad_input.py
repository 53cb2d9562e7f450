"""Bad input: a clear ParameterError naming the argument and what is allowed, never a kernel crash."""

import math

import numpy as np
import pytest

import fx


@pytest.mark.parametrize("capacity", [0, -5, 2.5, "10", True])
def test_capacity_must_be_a_positive_integer(capacity):
    with pytest.raises(fx.ParameterError, match=r"capacity=.* use an integer >= 1"):
        fx.Particles(capacity=capacity)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(pos=[0, 0, 0]), r"pos has shape \(3,\); allowed: an array of shape \(n, 3\)"),
        (dict(pos=[[0, 0]]), r"pos has shape \(1, 2\)"),
        (dict(pos="here"), r"pos has shape None"),
        (dict(pos=[[0, 0, 0]], vel=[[1, 2, 3], [4, 5, 6]]), r"vel has shape \(2, 3\); allowed: 3 numbers, or an array of shape \(1, 3\)"),
        (dict(pos=[[0, 0, 0], [1, 1, 1]], mass=[1.0, 2.0, 3.0]), r"mass has shape \(3,\)"),
        (dict(pos=[[0, 0, 0]], mass=-1.0), r"mass\[0\]=-1.0 is out of range; allowed: a finite number > 0"),
        (dict(pos=[[0, 0, 0]], mass=0.0), r"mass\[0\]=0.0 is out of range"),
        (dict(pos=[[0, 0, 0]], mass=math.inf), r"mass\[0\]=inf is out of range"),
        (dict(pos=[[0, 0, 0], [1, 1, 1]], mass=[1.0, math.nan]), r"mass\[1\]=nan is out of range"),
        (dict(pos=[[0, math.nan, 0]]), r"pos\[0\]=nan is out of range"),
        (dict(pos=[[0, 0, 0]], life=0.0), r"life\[0\]=0.0 is out of range; allowed: a number > 0"),
        (dict(pos=[[0, 0, 0]], color=[1, 0, 0]), r"column 'color' was not allocated"),
    ],
)
def test_add_rejects_bad_arrays(kwargs, message):
    p = fx.Particles(capacity=4)
    with pytest.raises(fx.ParameterError, match=message):
        p.add(**kwargs)
    assert p.count == 0


def test_unknown_column_is_refused():
    with pytest.raises(fx.ParameterError, match=r"columns entry='colour' is not allowed; use one of color, size"):
        fx.Particles(capacity=4, columns=["colour"])


@pytest.mark.parametrize("dt", [0.0, -0.1, math.nan, math.inf, "0.1"])
def test_dt_must_be_positive_and_finite(dt):
    p = fx.Particles(capacity=1)
    with pytest.raises(fx.ParameterError, match=r"dt=.*allowed: a finite number > 0"):
        fx.Simulation(p, dt=dt)


def test_substeps_must_be_a_positive_integer():
    with pytest.raises(fx.ParameterError, match=r"substeps=0 is not allowed; use an integer >= 1"):
        fx.Simulation(fx.Particles(capacity=1), substeps=0)


def test_forces_and_integrator_must_be_what_they_say():
    p = fx.Particles(capacity=1)
    with pytest.raises(fx.ParameterError, match=r"forces\[1\]='gravity' is not a force"):
        fx.Simulation(p, forces=[fx.Gravity(), "gravity"])
    with pytest.raises(fx.ParameterError, match=r"integrator='rk4' is not allowed"):
        fx.Simulation(p, integrator="rk4")


def test_spring_index_out_of_range():
    p = fx.Particles(capacity=4)
    p.add(pos=np.zeros((2, 3)))
    with pytest.raises(fx.ParameterError, match=r"pairs contains particle id 5, which is not a live particle \(live ids: 0..1\)"):
        fx.Simulation(p, forces=[fx.Springs([(0, 1), (1, 5)])])


@pytest.mark.parametrize(
    "pairs, message",
    [
        ([0, 1], r"pairs has shape \(2,\)"),
        ([(0.0, 1.0)], r"integer particle ids of shape \(S, 2\)"),
        ([(1, 1)], r"pairs\[0\]=\[1, 1\] joins a particle to itself"),
    ],
)
def test_spring_pairs_must_be_distinct_integer_ids(pairs, message):
    with pytest.raises(fx.ParameterError, match=message):
        fx.Springs(pairs)


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: fx.Springs([(0, 1)], ks=0.0), r"ks\[0\]=0.0 is out of range; allowed: a finite number > 0"),
        (lambda: fx.Springs([(0, 1)], rest=-1.0), r"rest\[0\]=-1.0 is out of range"),
        (lambda: fx.Drag(-0.1), r"c=-0.1 is out of range; allowed: a finite number >= 0"),
        (lambda: fx.Gravity((0, math.nan, 0)), r"g=.* use three finite numbers"),
        (lambda: fx.Gravity(9.81), r"g=9.81 is not allowed; use three finite numbers"),
        (lambda: fx.Wind((1, 0, 0), rate=0.0), r"rate=0.0 is out of range"),
        (lambda: fx.PlaneWall(normal=(0, 0, 0)), r"normal=.* has zero length"),
        (lambda: fx.SpherePenalty(radius=0.0), r"radius=0.0 is out of range"),
        (lambda: fx.Attractor(softening=0.0), r"softening=0.0 is out of range"),
        (lambda: fx.CurlNoise(modes=0), r"modes=0 is not allowed; use an integer >= 1"),
        (lambda: fx.Constant(), r"Constant needs exactly one of force="),
    ],
)
def test_force_parameters_are_checked(make, message):
    with pytest.raises(fx.ParameterError, match=message):
        make()


def test_errors_share_one_base_class():
    for error in (fx.ParameterError, fx.StabilityError, fx.NumericalError, fx.CapacityError,
                  fx.OutputError, fx.RuntimeConfigError):
        assert issubclass(error, fx.FxError)
