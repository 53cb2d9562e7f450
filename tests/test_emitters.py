"""Emitters: exact counts at any frame rate, bursts, the capacity policy, shape statistics, checks."""

import math

import numpy as np
import pytest

import fx
from fx.emitters import Birth, Burst, Emitter, Flight, Shape, Velocity, cone_directions
from fx.looks import LifeLook

N = 40_000
CHI2_19_DOF_AT_1E3 = 43.82  # chi-square critical value, 19 degrees of freedom, p = 0.001


def assert_uniform(values, lo, hi, bins=20):
    """Pearson's chi-square test of a histogram against the uniform distribution on [lo, hi]
    (the seeds are fixed, so this either always passes or always fails)."""
    values = np.asarray(values)
    assert values.min() >= lo - 1e-9 and values.max() <= hi + 1e-9
    counts = np.histogram(values, bins=bins, range=(lo, hi))[0]
    expected = len(values) / bins
    chi2 = float(((counts - expected) ** 2 / expected).sum())
    assert chi2 < CHI2_19_DOF_AT_1E3, f"chi-square {chi2:.1f} for {bins} bins"


def run_emitter(fps, seconds=3.0, **kwargs):
    p = fx.Particles(capacity=kwargs.pop("capacity", 5000))
    emitter = Emitter(p, "test", key=1, birth=Birth(life=(100.0, 100.0)), **kwargs)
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
    counts = [
        run_emitter(30, bursts=[Burst(time=0.0, count=1, cycles=80, interval=0.03, probability=0.5)], seed=seed)[
            0
        ].spawned
        for seed in (1, 1, 2)
    ]
    assert counts[0] == counts[1] and 25 < counts[0] < 55 and counts[2] != counts[0]


def test_a_rate_stream_is_born_evenly_spaced_in_time_within_frames():
    # one particle every 1/90 s at a point, flying at 9 m/s: spawned three a frame at 30 fps,
    # they lie 0.1 m apart along their path, not in clumps born together
    p = fx.Particles(64)
    emitter = Emitter(
        p, "stream", key=1, rate=90.0, velocity=Velocity((1, 0, 0), speed=(9.0, 9.0)), birth=Birth(life=(10.0, 10.0))
    )
    sim = fx.Simulation(p, forces=[], dt=1 / 30)
    for frame in range(4):
        sim.step()
        emitter.emit(frame / 30, 1 / 30)  # after stepping the frame, as scenes do
    state = p.state()
    assert len(state["id"]) == 12
    np.testing.assert_allclose(np.sort(state["pos"][:, 0]), 0.1 * np.arange(12), atol=1e-5)
    np.testing.assert_allclose(state["age"], state["pos"][:, 0] / 9.0, atol=1e-6)


def test_a_flight_is_the_exact_motion_under_gravity_and_linear_drag():
    flight = Flight(gravity=(0.0, -9.81, 0.0), coupling=2.0, air=(3.0, 0.0, 0.0))
    x0, v0 = np.array([[0.0, 1.0, 0.0]]), np.array([[1.0, 4.0, -2.0]])
    t = np.array([0.4])
    x, v = flight.fly(x0, v0, t)
    # RK4 on a = g + k (w - v) with 4000 steps as the reference
    xs, vs, h = x0[0].copy(), v0[0].copy(), 0.4 / 4000

    def accel(vel):
        return np.array([0.0, -9.81, 0.0]) + 2.0 * (np.array([3.0, 0.0, 0.0]) - vel)

    for _ in range(4000):
        k1v, k1x = accel(vs), vs
        k2v, k2x = accel(vs + h / 2 * k1v), vs + h / 2 * k1v
        k3v, k3x = accel(vs + h / 2 * k2v), vs + h / 2 * k2v
        k4v, k4x = accel(vs + h * k3v), vs + h * k3v
        xs, vs = xs + h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x), vs + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    np.testing.assert_allclose(x[0], xs, atol=1e-10)
    np.testing.assert_allclose(v[0], vs, atol=1e-10)
    back, speed = flight.fly(x, v, -t)  # and it runs backwards to where it started
    np.testing.assert_allclose(back, x0, atol=1e-12)
    np.testing.assert_allclose(speed, v0, atol=1e-12)
    free, _ = Flight(gravity=(0.0, -10.0, 0.0)).fly(x0, v0, t)
    np.testing.assert_allclose(free[0], [0.4, 1.0 + 1.6 - 0.8, -0.8], atol=1e-12)


def test_a_full_pool_drops_new_particles_and_counts_them():
    emitter, p = run_emitter(30, seconds=1.0, rate=100.0, capacity=10)
    assert p.count == 10 and emitter.spawned == 10 and emitter.dropped == 90


def test_a_nearly_full_pool_keeps_the_first_of_per_particle_origins():
    p = fx.Particles(capacity=5)
    emitter = Emitter(p, "test", key=1, birth=Birth(life=(10.0, 10.0)))
    origins = np.arange(24.0).reshape(8, 3)
    ids = emitter.spawn(8, origin=origins, inherit=origins * 0, since=np.zeros(8))
    assert len(ids) == 5 and emitter.dropped == 3
    np.testing.assert_array_equal(p.state()["pos"], origins[:5])


def test_ball_positions_are_uniform_in_volume():
    pos = Shape.ball((0, 0, 0), 2.0).sample(3, np.arange(N))
    r = np.linalg.norm(pos, axis=1)
    assert r.max() <= 2.0
    # the fraction inside radius R/2 of a uniform ball is 1/8
    assert np.mean(r < 1.0) == pytest.approx(1 / 8, abs=0.01)
    np.testing.assert_allclose(pos.mean(axis=0), 0, atol=0.03)
    assert_uniform((r / 2.0) ** 3, 0, 1)  # the volume inside r grows as r^3
    assert_uniform(pos[:, 2] / r, -1, 1)  # and its direction is uniform (Archimedes)


def test_sphere_positions_are_uniform_on_the_shell():
    pos = Shape.sphere((1, 2, 3), 0.5).sample(4, np.arange(N)) - [1, 2, 3]
    np.testing.assert_allclose(np.linalg.norm(pos, axis=1), 0.5, rtol=1e-12)
    assert_uniform(pos[:, 1] / 0.5, -1, 1)  # a uniform sphere has uniform height (Archimedes)
    assert_uniform(np.arctan2(pos[:, 2], pos[:, 0]), -math.pi, math.pi)


def test_disk_positions_are_uniform_in_area_in_the_plane_of_the_axis():
    axis = np.array([1.0, 1.0, 0.0]) / math.sqrt(2)
    pos = Shape.disk((0, 0, 0), 3.0, axis).sample(5, np.arange(N))
    np.testing.assert_allclose(pos @ axis, 0, atol=1e-12)
    r = np.linalg.norm(pos, axis=1)
    assert_uniform((r / 3.0) ** 2, 0, 1)  # the area inside r grows as r^2
    u = np.cross(axis, [0.0, 0.0, 1.0])
    assert_uniform(np.arctan2(pos @ np.cross(axis, u), pos @ u), -math.pi, math.pi)


def test_box_and_line_positions_are_uniform_and_independent():
    pos = Shape.box((0, 1, 0), (2.0, 4.0, 1.0)).sample(6, np.arange(N))
    for k, side in enumerate((2.0, 4.0, 1.0)):
        assert_uniform(pos[:, k] - (1.0 if k == 1 else 0.0), -side / 2, side / 2)
    assert np.abs(np.corrcoef(pos.T)[np.triu_indices(3, 1)]).max() < 0.02
    line = Shape.line((0, 0, 0), (3.0, 0.0, 4.0)).sample(7, np.arange(N))
    np.testing.assert_allclose(np.cross(line, [3.0, 0.0, 4.0]), 0, atol=1e-12)  # on the segment
    assert_uniform(line @ np.array([0.6, 0.0, 0.8]), -2.5, 2.5)


def test_speeds_lives_and_tints_are_uniform_over_their_ranges():
    p = fx.Particles(N, columns=["tint"])
    tints = ((1, 0, 0), (0, 1, 0), (0, 0, 1), (1, 1, 0))
    Emitter(
        p, "test", key=3, seed=8, velocity=Velocity(speed=(2.0, 5.0)), birth=Birth(life=(0.5, 1.5), tints=tints)
    ).spawn(N)
    state = p.state()
    assert_uniform(np.linalg.norm(state["vel"], axis=1), 2.0, 5.0)
    assert_uniform(state["life"], 0.5, 1.5)
    picks = np.array([tints.index(tuple(row)) for row in np.rint(state["tint"]).astype(int)])
    assert np.bincount(picks).min() > N / 4 * 0.97


def test_cone_directions_are_uniform_on_the_cap():
    d = cone_directions((0, 1, 0), 30.0, seed=5, index=np.arange(40_000))
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1, rtol=1e-12)
    cos = d[:, 1]
    assert cos.min() >= math.cos(math.radians(30)) - 1e-12
    assert_uniform(cos, math.cos(math.radians(30)), 1.0)
    # uniform on the cap: cos(theta) uniform in [cos 30, 1]
    assert cos.mean() == pytest.approx((1 + math.cos(math.radians(30))) / 2, abs=0.002)
    azimuth = np.arctan2(d[:, 2], d[:, 0])
    assert np.histogram(azimuth, bins=8)[0].min() > 4500  # 5000 expected per octant


def test_cone_positions_fill_the_cone_uniformly():
    pos = Shape.cone((0, 0, 0), (0, 1, 0), 20.0, 2.0).sample(6, np.arange(40_000))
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
    look = LifeLook(p, ((0.0, 1.0), (1.0, 0.0)), color=((0.0, (1, 1, 1)), (1.0, (1, 0, 0))))
    look.apply(0)
    np.testing.assert_allclose(p.state()["color"], [[1.0, 0.5, 0.5]] * 3, rtol=1e-6)


def test_life_look_scales_size_over_life():
    p = fx.Particles(capacity=2, columns=["tint", "color", "size", "birth_size"])
    emitter = Emitter(p, "test", key=3, birth=Birth(life=(2.0, 2.0), radius=(0.02, 0.02)))
    emitter.spawn(2)
    sim = fx.Simulation(p, forces=[], dt=0.5)
    sim.run(3)  # u = 0.75 between (0.5, 2) and (1, 0): factor 1
    LifeLook(p, size=((0.0, 1.0), (0.5, 2.0), (1.0, 0.0))).apply(0)
    np.testing.assert_allclose(p.state()["size"], [0.02, 0.02], rtol=1e-6)
    with pytest.raises(fx.ParameterError, match="size and birth_size columns"):
        LifeLook(fx.Particles(capacity=1, columns=["tint", "color"]), size=((0, 1), (1, 2)))


def test_a_burst_with_more_than_a_thousand_cycles_draws_each_cycle_anew():
    # each cycle fires with its own draw: with 1,000 or more cycles no two bursts share one
    bursts = [
        Burst(time=0.0, count=1, cycles=3000, interval=0.001, probability=0.5),
        Burst(time=0.0005, count=1, cycles=3000, interval=0.001, probability=0.5),
    ]
    emitter = Emitter(fx.Particles(8), "test", key=1, bursts=bursts)
    fired = np.zeros((2, 3000), bool)
    for cycle in range(3000):  # one cycle of each burst per 1 ms frame: the first at its start, the second halfway
        births = emitter.birth_times(cycle * 0.001, 0.001)
        fired[0, cycle] = np.any(np.isclose(births, cycle * 0.001))
        fired[1, cycle] = np.any(np.isclose(births, cycle * 0.001 + 0.0005))
    assert 0.45 < fired.mean() < 0.55
    assert np.mean(fired[0] == fired[1]) < 0.56  # independent: they agree about half the time
    assert np.mean(fired[0, 1:] == fired[1, :-1]) < 0.56  # not the same draws shifted by one


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: Shape.disk((0, 0, 0), 1.0, axis=(0, 0, 0)), r"axis=\(0, 0, 0\) has zero length"),
        (lambda: Shape.ball((0, 0, float("nan")), 1.0), r"center=.* is not allowed; use three finite numbers"),
        (lambda: Shape.ball((0, 0, 0), -1.0), r"radius=-1.0 is out of range"),
        (lambda: Shape.box((0, 0, 0), (1, -1, 1)), r"extent=.* use three lengths >= 0"),
        (lambda: Velocity(speed=(5, 1)), r"speed=\(5.0, 1.0\) is not allowed; use \(lo, hi\) with lo <= hi"),
        (lambda: Velocity(speed=(-1, 1)), r"speed\[0\]=-1.0 is out of range"),
        (lambda: Velocity(direction=(0, 0, 0)), r"direction=\(0, 0, 0\) has zero length"),
        (lambda: Birth(life=(2, 1)), r"life=\(2.0, 1.0\) is not allowed"),
        (lambda: Birth(life=(0, 1)), r"life\[0\]=0.0 is out of range"),
        (lambda: Birth(mass=0.0), r"mass=0.0 is out of range"),
        (lambda: Birth(tints=((1, 0),)), r"tints=.* is not allowed"),
        (lambda: Birth(tints=((1, 0, -1),)), r"tints\[0\]=-1.0 is out of range"),
        (lambda: Birth(radius=(0.02, 0.01)), r"radius=\(0.02, 0.01\) is not allowed"),
        (lambda: Emitter(fx.Particles(4), "two words", key=1), r"name='two words' is not allowed"),
        (
            lambda: Emitter(fx.Particles(4), "e", key=1, shape="ball"),
            r"shape='ball' is not allowed; use fx.emitters.Shape",
        ),
        (
            lambda: Emitter(fx.Particles(4), "e", key=1, birth=Birth(radius=(0.01, 0.02))),
            r"needs the pool's size column",
        ),
        (
            lambda: Emitter(fx.Particles(4), "e", key=1, birth=Birth(tints=((1, 0, 0),))),
            r"needs the pool's tint column",
        ),
        (lambda: Emitter(fx.Particles(4), "e", key=1, birth=Birth(tumble=3.0)), r"orientation and angvel columns"),
        (lambda: LifeLook(fx.Particles(4, columns=["color"])), r"LifeLook needs the pool's tint column"),
    ],
)
def test_bad_emitter_settings_are_refused_naming_the_value(make, message):
    with pytest.raises(fx.ParameterError, match=message):
        make()


def test_a_disk_is_round_whatever_the_length_of_its_axis():
    # the axis is a direction: a disk about (0, 3, 0) is the same disk as about (0, 1, 0)
    one = Shape.disk((0, 0, 0), 1.0, (0, 1, 0)).sample(2, np.arange(2000))
    three = Shape.disk((0, 0, 0), 1.0, (0, 3, 0)).sample(2, np.arange(2000))
    np.testing.assert_allclose(one, three, atol=1e-12)
    assert np.linalg.norm(three, axis=1).max() <= 1.0
