"""Rotation (fx.Rotation): spin-up under torque, torque-free precession, unit quaternions."""

import math

import numpy as np
import pytest
from helpers import by_precision

import fx


def spinning(w, inertia, torques=(), dt=1e-3, mass=1.0, orientation=(1, 0, 0, 0)):
    p = fx.Particles(capacity=1, columns=["orientation", "angvel"])
    p.add(pos=[[0, 0, 0]], mass=mass, orientation=orientation, angvel=w)
    sim = fx.Simulation(p, forces=[], dt=dt, rotation=fx.Rotation(inertia, torques))
    return p, sim


def test_constant_torque_spins_up_linearly():
    # tau about a principal axis, w along it: no gyroscopic term, w_z(t) = tau t / (m I_z)
    inertia = fx.thin_plate(0.02, 0.01)
    p, sim = spinning([0, 0, 0.5], inertia, [fx.ConstantTorque((0, 0, 2e-5))], dt=0.01, mass=0.01)
    rates = []
    for _ in range(5):
        sim.run(20)
        rates.append(sim.state()["angvel"][0, 2])
    expected = 0.5 + 2e-5 / (0.01 * inertia[2]) * 0.2 * np.arange(1, 6)
    np.testing.assert_allclose(rates, expected, rtol=by_precision(1e-5, 1e-12))


def test_torque_free_symmetric_body_precesses_at_the_analytic_rate():
    # I1 = I2 = 1, I3 = 2: in the body frame w_perp turns about z at W = (I3 - I1) / I1 * w3
    inertia, w0 = (1.0, 1.0, 2.0), np.array([0.3, 0.0, 2.0])
    p, sim = spinning(w0, inertia, dt=1e-2)
    precession = (inertia[2] - inertia[0]) / inertia[0] * w0[2]
    sim.run(300)
    t = sim.time
    expected = [0.3 * math.cos(precession * t), 0.3 * math.sin(precession * t), 2.0]
    np.testing.assert_allclose(sim.state()["angvel"][0], expected, atol=by_precision(2e-5, 1e-8))


def test_angular_momentum_is_conserved_in_the_world_frame():
    # an asymmetric plate tumbling freely: L = R(q) I w stays fixed while w and q wander
    inertia = fx.thin_plate(0.03, 0.01)
    p, sim = spinning([1.0, 2.0, 0.5], inertia, dt=2e-3)

    def world_momentum():
        state = sim.state()
        w, (qw, qx, qy, qz) = state["angvel"][0].astype(float), state["orientation"][0].astype(float)
        rot = np.array(
            [
                [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qw * qz), 2 * (qx * qz + qw * qy)],
                [2 * (qx * qy + qw * qz), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qw * qx)],
                [2 * (qx * qz - qw * qy), 2 * (qy * qz + qw * qx), 1 - 2 * (qx * qx + qy * qy)],
            ]
        )
        return rot @ (np.array(inertia) * w)

    start = world_momentum()
    sim.run(500)
    assert np.abs(sim.state()["angvel"][0] - [1.0, 2.0, 0.5]).max() > 0.1  # it really tumbles
    # the orientation update is second order (mid-step angular velocity): 1.6e-6 relative here
    np.testing.assert_allclose(world_momentum(), start, atol=1e-5 * np.linalg.norm(start))


def test_quaternions_stay_unit_over_ten_thousand_steps():
    p, sim = spinning([3.0, -7.0, 11.0], fx.thin_plate(0.02, 0.015), [fx.AngularDrag(1e-9)], dt=1 / 60, mass=1e-3)
    sim.run(10_000)
    assert abs(np.linalg.norm(sim.state()["orientation"][0]) - 1) < 1e-6


def test_rotation_needs_the_columns():
    p = fx.Particles(capacity=1)
    p.add(pos=[[0, 0, 0]])
    with pytest.raises(
        fx.ParameterError,
        match=r"rotation needs the pool's columns orientation and angvel; missing: orientation, angvel",
    ):
        fx.Simulation(p, rotation=fx.Rotation((1, 1, 1)))
    with pytest.raises(fx.ParameterError, match=r"inertia=.* use three positive moments"):
        fx.Rotation((1, 0, 1))


def test_a_non_finite_spin_is_caught_and_the_old_orientation_kept():
    p, sim = spinning([0, 0, 0.5], (1.0, 1.0, 2.0), dt=0.01)
    sim.run(2)
    snap = sim.snapshot()
    snap.pools["particles"].columns["angvel"][0, 0] = np.nan
    sim.restore(snap)
    before = sim.state()["orientation"][0].copy()
    with pytest.raises(
        fx.NumericalError, match=r"particle id 0 of pool 'particles' got a non-finite orientation/angvel"
    ):
        sim.step()
    np.testing.assert_array_equal(sim.state()["orientation"][0], before)


def test_spin_damping_below_a_height_stops_landed_bodies_and_spares_flying_ones():
    # about a principal axis there is no gyroscopic term, and the torque is held over each substep h:
    # below the height w_z = w0 (1 - h c / (m I_z))^n after n substeps (exp(-c t / (m I_z)) as h -> 0)
    inertia, c, mass = (1.0, 1.0, 2.0), 0.3, 0.5
    p = fx.Particles(capacity=2, columns=["orientation", "angvel"])
    p.add(pos=[[0, 0.01, 0], [0, 1.0, 0]], mass=mass, angvel=[0, 0, 4.0])
    damping = fx.SpinDampingBelow(c, height=0.02)
    sim = fx.Simulation(p, forces=[], dt=0.01, rotation=fx.Rotation(inertia, [damping]))
    sim.run(100)
    w = sim.state()["angvel"]
    h, n = sim.dt / sim.substeps, 100 * sim.substeps
    assert w[0, 2] == pytest.approx(4.0 * (1 - h * c / (mass * inertia[2])) ** n, rel=by_precision(1e-5, 1e-12))
    assert w[1, 2] == 4.0  # above the height: no torque at all
    assert repr(damping) == "SpinDampingBelow(c=0.3, height=0.02)"
    with pytest.raises(fx.ParameterError, match=r"c=-1.0 is out of range"):
        fx.SpinDampingBelow(-1.0, 0.0)


def test_quaternion_numpy_twins_match_the_kernel_versions():
    import taichi as ti

    from fx import quat

    n = 64
    rng = np.random.default_rng(5)
    a, b = (rng.standard_normal((n, 4)) for _ in range(2))
    a /= np.linalg.norm(a, axis=1, keepdims=True)
    r = rng.standard_normal((n, 3)) * np.geomspace(1e-7, 3.0, n)[:, None]  # small angles: both use their limits
    v = rng.standard_normal((n, 3))
    real = fx.runtime.real()
    fields = {
        name: ti.Vector.field(width, real, n)
        for name, width in (("a", 4), ("b", 4), ("r", 3), ("v", 3), ("product", 4), ("exp", 4), ("rotated", 3))
    }
    for name, values in (("a", a), ("b", b), ("r", r), ("v", v)):
        fields[name].from_numpy(values.astype(np.float64 if real == ti.f64 else np.float32))

    @ti.kernel
    def evaluate():
        for k in range(n):
            fields["product"][k] = quat.multiply(fields["a"][k], fields["b"][k])
            fields["exp"][k] = quat.exp(fields["r"][k])
            fields["rotated"][k] = quat.rotate(fields["a"][k], fields["v"][k])

    evaluate()
    a, b, r, v = (fields[name].to_numpy().astype(float) for name in ("a", "b", "r", "v"))  # the inputs as stored
    tol = by_precision(2e-6, 1e-14)
    np.testing.assert_allclose(fields["product"].to_numpy(), quat.multiply_np(a, b), atol=tol)
    np.testing.assert_allclose(fields["exp"].to_numpy(), quat.exp_np(r), atol=tol)
    conjugate = a * [1, -1, -1, -1]
    pure = np.concatenate([np.zeros((n, 1)), v], axis=1)
    rotated = quat.multiply_np(quat.multiply_np(a, pure), conjugate)[:, 1:]  # q (0, v) q*
    np.testing.assert_allclose(fields["rotated"].to_numpy(), rotated, atol=4 * tol * np.abs(v).max())
