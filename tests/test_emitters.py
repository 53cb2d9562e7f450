"""Emitters: exact counts at any frame rate, bursts, the capacity policy, shape statistics."""

import math

import numpy as np
import pytest

import fx
from fx.emitters import Burst, Emitter, cone_directions, sample_shape


def run_emitter(fps, seconds=3.0, **kwargs):
    p = fx.Particles(capacity=kwargs.pop("capacity", 5000))
    emitter = Emitter(p, key=1, life=(100.0, 100.0), **kwargs)
    frames = int(round(seconds * fps))
    for frame in range(frames):
        emitter.emit(frame / fps, 1.0 / fps)
    return emitter, p


@pytest.mark.parametrize("fps", [24, 30, 60])
def test_rate_emission_is_exact_at_any_frame_rate(fps):
    emitter, p = run_emitter(fps, rate=37.0)  # 37/s for 3 s: 111, with the fractions carried over
    assert emitter.spawned == 111 and p.count == 111


@pytest.mark.parametrize("fps", [30, 60])
def test_bursts_fire_their_counts_on_time(fps):
    bursts = [Burst(time=0.5, count=40, cycles=3, interval=0.75), Burst(time=2.9, count=7)]
    emitter, p = run_emitter(fps, bursts=bursts)
    assert emitter.spawned == 3 * 40 + 7


def test_burst_probability_is_deterministic():
    counts = [run_emitter(30, bursts=[Burst(time=0.0, count=1, cycles=80, interval=0.03, probability=0.5)],
                          seed=seed)[0].spawned for seed in (1, 1, 2)]
    assert counts[0] == counts[1] and 25 < counts[0] < 55 and counts[2] != counts[0]


def test_a_full_pool_drops_new_particles_and_counts_them():
    emitter, p = run_emitter(30, seconds=1.0, rate=100.0, capacity=10)
    assert p.count == 10 and emitter.spawned == 10 and emitter.dropped == 90


def test_ball_positions_are_uniform_in_volume():
    pos = sample_shape("ball", (0, 0, 0), 2.0, None, None, seed=3, index=np.arange(40_000))
    r = np.linalg.norm(pos, axis=1)
    assert r.max() <= 2.0
    # the fraction inside radius R/2 of a uniform ball is 1/8
    assert np.mean(r < 1.0) == pytest.approx(1 / 8, abs=0.01)
    np.testing.assert_allclose(pos.mean(axis=0), 0, atol=0.03)


def test_cone_directions_are_uniform_on_the_cap():
    d = cone_directions((0, 1, 0), 30.0, seed=5, index=np.arange(40_000))
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1, rtol=1e-12)
    cos = d[:, 1]
    assert cos.min() >= math.cos(math.radians(30)) - 1e-12
    # uniform on the cap: cos(theta) uniform in [cos 30, 1]
    assert cos.mean() == pytest.approx((1 + math.cos(math.radians(30))) / 2, abs=0.002)
    azimuth = np.arctan2(d[:, 2], d[:, 0])
    assert np.histogram(azimuth, bins=8)[0].min() > 4500  # 5000 expected per octant


def test_cone_positions_fill_the_cone_uniformly():
    pos = sample_shape("cone", (0, 0, 0), 2.0, (20.0, 0, 0), (0, 1, 0), seed=6, index=np.arange(40_000))
    depth = pos[:, 1]
    radial = np.hypot(pos[:, 0], pos[:, 2])
    assert depth.min() >= 0 and depth.max() <= 2.0
    assert np.all(radial <= depth * math.tan(math.radians(20)) + 1e-12)
    # uniform in volume: the part below half the length holds (1/2)^3 = 1/8 of the particles
    assert np.mean(depth < 1.0) == pytest.approx(1 / 8, abs=0.01)


def test_life_look_applies_brightness_and_colour_ramps():
    p = fx.Particles(capacity=3, columns=["tint", "color"])
    p.add(pos=np.zeros((3, 3)), life=1.0, tint=[[2.0, 2.0, 2.0]] * 3)
    sim = fx.Simulation(p, forces=[], dt=0.25)
    sim.run(2)  # age 0.5: brightness 0.5 between (0, 1) and (1, 0); colour halfway white -> red
    look = fx.emitters.LifeLook(p, ((0.0, 1.0), (1.0, 0.0)), colour=((0.0, (1, 1, 1)), (1.0, (1, 0, 0))))
    look.apply(0)
    np.testing.assert_allclose(p.state()["color"], [[1.0, 0.5, 0.5]] * 3, rtol=1e-6)


def test_life_look_scales_size_over_life():
    p = fx.Particles(capacity=2, columns=["tint", "color", "size", "birth_size"])
    emitter = Emitter(p, key=3, sizes=(0.02, 0.02), life=(2.0, 2.0))
    emitter.spawn(2)
    sim = fx.Simulation(p, forces=[], dt=0.5)
    sim.run(3)  # u = 0.75 between (0.5, 2) and (1, 0): factor 1
    fx.emitters.LifeLook(p, size=((0.0, 1.0), (0.5, 2.0), (1.0, 0.0))).apply(0)
    np.testing.assert_allclose(p.state()["size"], [0.02, 0.02], rtol=1e-6)
    with pytest.raises(fx.ParameterError, match="size and birth_size columns"):
        fx.emitters.LifeLook(fx.Particles(capacity=1, columns=["tint", "color"]), size=((0, 1), (1, 2)))
