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
        (
            dict(pos=[[0, 0, 0]], vel=[[1, 2, 3], [4, 5, 6]]),
            r"vel has shape \(2, 3\); allowed: 3 numbers, or an array of shape \(1, 3\)",
        ),
        (dict(pos=[[0, 0, 0], [1, 1, 1]], mass=[1.0, 2.0, 3.0]), r"mass has shape \(3,\)"),
        (dict(pos=[[0, 0, 0]], mass=-1.0), r"mass\[0\]=-1.0 is out of range; allowed: a number in \[1e-18, 1e\+18\]"),
        (dict(pos=[[0, 0, 0]], mass=0.0), r"mass\[0\]=0.0 is out of range"),
        (dict(pos=[[0, 0, 0]], mass=math.inf), r"mass\[0\]=inf is out of range"),
        (dict(pos=[[0, 0, 0], [1, 1, 1]], mass=[1.0, math.nan]), r"mass\[1\]=nan is out of range"),
        (dict(pos=[[0, math.nan, 0]]), r"pos\[0\]=nan is out of range"),
        (dict(pos=[[0, 0, 0]], life=0.0), r"life\[0\]=0.0 is out of range; allowed: a number in \(0, inf\]"),
        (dict(pos=[[0, 0, 0]], color=[1, 0, 0]), r"column 'color' was not allocated"),
        # beyond float32's range (stored as inf) or so small that 1/m overflows
        (dict(pos=[[0, 0, 1e39]]), r"pos\[0\]=1e\+39 is out of range"),
        (dict(pos=[[0, 0, 0]], mass=1e300), r"mass\[0\]=1e\+300 is out of range"),
        (dict(pos=[[0, 0, 0]], mass=1e-40), r"mass\[0\]=1e-40 is out of range"),
        # no silent broadcasting, no truthy strings
        (dict(pos=[[0, 0, 0], [1, 1, 1]], vel=[[1], [2]]), r"vel has shape \(2, 1\)"),
        (dict(pos=[[0, 0, 0]], mass=True), r"mass=True is not allowed; use a number"),
        (dict(pos=[[0, 0, 0]], mass="1"), r"mass='1' is not allowed; use a number"),
        (dict(pos=[[0, 0, 0]], pinned="no"), r"pinned='no' is not allowed; use True/False"),
    ],
)
def test_add_rejects_bad_arrays(kwargs, message):
    p = fx.Particles(capacity=4)
    with pytest.raises(fx.ParameterError, match=message):
        p.add(**kwargs)
    assert p.count == 0


def test_unknown_column_is_refused():
    with pytest.raises(fx.ParameterError, match=r"columns entry='colour' is not allowed; use one of color, tint, size"):
        fx.Particles(capacity=4, columns=["colour"])
    with pytest.raises(fx.ParameterError, match=r"columns='color' is not allowed; use a list of names"):
        fx.Particles(capacity=4, columns="color")


def test_column_values_are_checked():
    p = fx.Particles(capacity=4, columns=["size", "orientation"])
    with pytest.raises(fx.ParameterError, match=r"size\[0\]=-1.0 is out of range"):
        p.add(pos=[[0, 0, 0]], size=-1.0)
    with pytest.raises(fx.ParameterError, match=r"orientation\[0\]=\[0.0, 0.0, 0.0, 0.0\] is not a rotation"):
        p.add(pos=[[0, 0, 0]], orientation=(0, 0, 0, 0))
    p.add(pos=[[0, 0, 0]], orientation=(2, 0, 0, 0))  # normalised on the way in
    np.testing.assert_array_equal(p.state()["orientation"], [[1, 0, 0, 0]])


@pytest.mark.parametrize("dt", [0.0, -0.1, math.nan, math.inf, "0.1"])
def test_dt_must_be_positive_and_finite(dt):
    p = fx.Particles(capacity=1)
    with pytest.raises(fx.ParameterError, match=r"dt=.*allowed: a number in \(0, 1e\+18\]"):
        fx.Simulation(p, dt=dt)


def test_substeps_must_be_a_positive_integer():
    with pytest.raises(fx.ParameterError, match=r"substeps=0 is not allowed; use an integer >= 1"):
        fx.Simulation(fx.Particles(capacity=1), substeps=0)


def test_forces_and_integrator_must_be_what_they_say():
    p = fx.Particles(capacity=1)
    with pytest.raises(fx.ParameterError, match=r"forces=Gravity\(g=\(0.0, -9.81, 0.0\)\) is not allowed; pass a list"):
        fx.Simulation(p, forces=fx.Gravity())
    with pytest.raises(fx.ParameterError, match=r"forces\[1\]='gravity' is not a force"):
        fx.Simulation(p, forces=[fx.Gravity(), "gravity"])
    with pytest.raises(fx.ParameterError, match=r"integrator='rk4' is not allowed"):
        fx.Simulation(p, integrator="rk4")


def test_spring_index_out_of_range():
    p = fx.Particles(capacity=4)
    p.add(pos=np.zeros((2, 3)))
    with pytest.raises(
        fx.ParameterError, match=r"pairs contains particle id 5, which is not a live particle \(live ids: 0..1\)"
    ):
        fx.Simulation(p, forces=[fx.Springs([(0, 1), (1, 5)])])


@pytest.mark.parametrize(
    "pairs, message",
    [
        ([0, 1], r"pairs has shape \(2,\)"),
        ([(0.0, 1.0)], r"pairs has dtype float64 or ids out of range; allowed: particle ids, integers >= 0"),
        ([(1, 1)], r"pairs\[0\]=\[1, 1\] joins a particle to itself"),
    ],
)
def test_spring_pairs_must_be_distinct_integer_ids(pairs, message):
    with pytest.raises(fx.ParameterError, match=message):
        fx.Springs(pairs)


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: fx.Springs([(0, 1)], ks=-1.0), r"ks\[0\]=-1.0 is out of range; allowed: a number in \[0, 1e\+18\]"),
        (lambda: fx.Springs([(0, 1)], rest=-1.0), r"rest\[0\]=-1.0 is out of range"),
        (lambda: fx.Drag(-0.1), r"c=-0.1 is out of range; allowed: a number in \[0, 1e\+18\]"),
        (lambda: fx.Gravity((0, math.nan, 0)), r"g=.* use three finite numbers"),
        (lambda: fx.Gravity(9.81), r"g=9.81 is not allowed; use three finite numbers"),
        (lambda: fx.Wind((1, 0, 0), coupling=-1.0), r"coupling=-1.0 is out of range"),
        (lambda: fx.PlaneWall(normal=(0, 0, 0)), r"normal=.* has zero length"),
        (lambda: fx.SpherePenalty(radius=0.0), r"radius=0.0 is out of range"),
        (lambda: fx.Attractor(softening=0.0), r"softening=0.0 is out of range"),
        (lambda: fx.CurlNoise(modes=0), r"modes=0 is not allowed; use an integer >= 1"),
        (lambda: fx.Constant(), r"Constant needs exactly one of force="),
        (lambda: fx.Drag(1e39), r"c=1e\+39 is out of range"),
        (lambda: fx.CurlNoise(seed=2**32), r"seed=4294967296 is not allowed; use an integer in \[0, 4294967295\]"),
        (lambda: fx.SpherePenalty(inside="no"), r"inside='no' is not allowed; use True or False"),
        (lambda: fx.Attractor(softening=1e-30), r"softening=1e-30 is out of range"),
    ],
)
def test_force_parameters_are_checked(make, message):
    with pytest.raises(fx.ParameterError, match=message):
        make()


def test_errors_share_one_base_class():
    for error in (
        fx.ParameterError,
        fx.StabilityError,
        fx.NumericalError,
        fx.CapacityError,
        fx.OutputError,
        fx.RuntimeConfigError,
    ):
        assert issubclass(error, fx.FxError)
