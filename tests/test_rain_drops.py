"""Rain's drop sizes (drops.sizes = "marshall-palmer"): the fall-speed fit against Gunn and
Kinzer's measurements, the drawn diameters against Marshall and Palmer, each drop at its own
terminal speed in the scene, value re-tunes, determinism, bad input."""

import subprocess
import sys
import textwrap

import numpy as np
import pytest

import effects
import fx
from effects.rain import D_MAX, D_MIN, STREAK_RADIUS, DropSizes, terminal_speed
from fx import runtime
from fx.emitters import TRAIT_STREAM
from fx.rng import uniform_np

SIZES = {"drops.sizes": "marshall-palmer"}

# Gunn and Kinzer (1949), terminal speeds of water drops in still air at sea level: D mm -> m/s
GUNN_KINZER = {1.0: 4.03, 2.0: 6.49, 3.0: 8.06, 4.0: 8.83, 5.0: 9.09}


def ks_statistic(sample, cdf) -> float:
    """sup |empirical CDF - cdf| of a sample (Kolmogorov-Smirnov)."""
    x = np.sort(sample)
    f = cdf(x)
    n = len(x)
    return float(max(np.max(np.arange(1, n + 1) / n - f), np.max(f - np.arange(n) / n)))


def test_the_fall_speed_fit_agrees_with_gunn_and_kinzer_within_2_percent():
    diameters = np.array(list(GUNN_KINZER))
    measured = np.array(list(GUNN_KINZER.values()))
    error = np.abs(terminal_speed(diameters) / measured - 1.0)
    assert error.max() < 0.02, dict(zip(diameters, error))  # 1.4 % at the most (3 mm)


@pytest.mark.parametrize("rain_rate", [1.0, 5.0, 25.0])
def test_drawn_diameters_follow_the_flux_and_leave_marshall_palmer_in_the_air(rain_rate):
    sizes = DropSizes(rain_rate)
    n = 20000
    d = sizes.diameters(uniform_np(12345, np.arange(n), TRAIT_STREAM))
    assert D_MIN <= d.min() and d.max() <= D_MAX
    # drawn: the flux N(D) v(D). KS at 1 % significance for n draws: 1.63 / sqrt(n) = 0.0115
    flux = ks_statistic(d, lambda x: sizes.flux_cdf(x) / sizes.flux_cdf(D_MAX))
    assert flux < 1.63 / np.sqrt(n), flux
    # in the air each drop counts for the time it spends there, 1 / v(D): that is N(D) itself
    weight = 1.0 / terminal_speed(d)
    mean = np.sum(weight * d) / np.sum(weight)
    assert abs(mean / sizes.mean_diameter - 1.0) < 0.01, (mean, sizes.mean_diameter)
    # and the flux is not N(D): its mean diameter is 9 % (1 mm/h) to 17 % (25 mm/h) larger
    assert d.mean() / sizes.mean_diameter - 1.0 > 0.05


def test_marshall_palmer_slope_and_means():
    sizes = DropSizes(5.0)
    assert sizes.slope == pytest.approx(4.1 * 5.0**-0.21)  # 2.92 1/mm
    # truncated exponential: <D> = D_MIN + 1/L - (D_MAX - D_MIN) / (exp(L (D_MAX - D_MIN)) - 1)
    span = D_MAX - D_MIN
    expected = D_MIN + 1.0 / sizes.slope - span / np.expm1(sizes.slope * span)
    assert sizes.mean_diameter == pytest.approx(expected, rel=1e-12)


def drops_in_the_air(effect, frames):
    for _ in range(frames):
        effect.scene.advance()
    live = effect.scene.snapshot().pools["drops"].live()
    band = (live["pos"][:, 1] > 1.0) & (live["pos"][:, 1] < 11.0)  # clear of where they are born and land
    return {key: value[band] for key, value in live.items()}


def test_in_the_scene_each_drop_falls_at_its_own_terminal_speed_and_the_air_is_marshall_palmer():
    effect = effects.build("rain", {**SIZES, "drops.rate": 300.0}, seed=3)
    sizes = effect.emitter("drops").traits
    drops = drops_in_the_air(effect, 240)  # 8 s: every drop in the air was born at the steady rate
    d = drops["size"].astype(float) * sizes.mean_diameter / STREAK_RADIUS
    speed = terminal_speed(d)
    # the wind blows along x: each drop falls at its own v(D), its coupling share v(D_MIN) / v(D)
    np.testing.assert_allclose(-drops["vel"][:, 1], speed, rtol=1e-4)
    np.testing.assert_allclose(drops["coupling"], terminal_speed(D_MIN) / speed, rtol=1e-5)
    n = len(d)
    assert n > 500
    statistic = ks_statistic(d, sizes.volume_cdf)
    assert statistic < 1.63 / np.sqrt(n), (statistic, n)
    # brightness D^2 / <D^2> and radius D / <D>: the mean drop looks like a uniform one
    brightness = drops["color"].sum(axis=1) / drops["tint"].sum(axis=1)
    assert abs(brightness.mean() - 1.0) < 0.1 and abs(drops["size"].mean() / STREAK_RADIUS - 1.0) < 0.05
    assert effect.emitter("drops").dropped == 0


def test_sizes_off_is_todays_rain():
    effect = effects.build("rain", {"drops.sizes": "uniform", "drops.rate": 300.0}, seed=3)
    assert effect.pool("drops").columns == ("tint", "color")  # today's pool: no size or coupling columns
    drops = drops_in_the_air(effect, 60)
    np.testing.assert_allclose(-drops["vel"][:, 1], 9.0, rtol=1e-5)


def test_a_value_retune_of_rain_with_sizes_compiles_nothing_and_equals_a_fresh_build():
    base = {**SIZES, "drops.rate": 200.0}
    effect = effects.build("rain", base, seed=1)
    for _ in range(3):
        effect.scene.advance()
    changes = {"drops.rain_rate": 20.0, "drops.area": 20.0, "wind.speed": -2.0, "wind.gust": 0.8}
    before = runtime.kernels_compiled()
    report = effect.retune(changes, seed=4)
    for _ in range(5):
        effect.scene.advance()
    assert runtime.kernels_compiled() == before and not report.layout
    fresh = effects.build("rain", {**base, **changes}, seed=4)
    for _ in range(5):
        fresh.scene.advance()
    fx.compare(effect.scene.snapshot(), fresh.scene.snapshot()).assert_equal()
    assert effect.retune({"drops.sizes": "uniform"}).layout == ("drops.sizes",)


def test_rain_with_sizes_is_bit_identical_across_thread_counts():
    script = textwrap.dedent(
        """
        import hashlib, sys
        import fx
        fx.init(threads=int(sys.argv[1]))
        from fx import state
        state.SERIAL_BELOW = 0
        import effects
        scene = effects.build("rain", {"drops.sizes": "marshall-palmer", "drops.rate": 300.0}, seed=2).scene
        for _ in range(40):
            scene.advance()
        h = hashlib.sha256()
        for pool in scene.snapshot().pools.values():
            live = pool.live()
            for key in sorted(live):
                h.update(key.encode() + live[key].tobytes())
        print(h.hexdigest())
        """
    )
    runs = [
        subprocess.run([sys.executable, "-c", script, str(t)], capture_output=True, text=True, timeout=300)
        for t in (1, 8, 8)
    ]
    assert all(run.returncode == 0 for run in runs), runs[0].stderr
    assert len({run.stdout for run in runs}) == 1


@pytest.mark.parametrize(
    "overrides, match",
    [
        ({"drops.sizes": "gamma"}, r"drops.sizes=gamma.*uniform.*marshall-palmer"),
        ({"drops.rain_rate": 0.0}, r"drops.rain_rate=0.0.*\[0.5, 100.0\] mm/h"),
    ],
)
def test_bad_drop_parameters_say_what_is_allowed(overrides, match):
    with pytest.raises(fx.ParameterError, match=match) as error:
        effects.build("rain", overrides)
    assert "\n" not in str(error.value)


def test_per_particle_wind_needs_the_coupling_column():
    with pytest.raises(fx.ParameterError, match="coupling column"):
        fx.Wind((1.0, 0.0, 0.0), coupling=2.0, per_particle=fx.Particles(4, columns=["tint"]))
