"""Frame-rate independence: a preset simulated at 30 and at 60 fps agrees at common times.

Physics is in SI units with every rate per second, emitters give each particle its own birth
time within the frame and fly it from there (fx.emitters.Flight), deaths are found at the exact
time age reaches life, and sub-emitters fire in the order deaths happened. So the same particles
(matched by id) exist at both frame rates, and they differ only by the integrators' step error.

Each preset states how closely the two agree at 2 s (PRESET.regression.fps_pos_atol, about 3x what
was measured: fireworks are exact but for float32, rain's gusting wind is sampled once a step,
dust and hair take symplectic Euler's step error), or why they cannot (fps_exempt: confetti's
flakes tumble chaotically).
"""

import pytest
import regression_cases

import effects
import fx

AT_SECONDS = 2.0


@pytest.mark.parametrize("name", effects.names())
def test_thirty_and_sixty_fps_agree_at_common_times(name):
    tolerance = regression_cases.case(name).fps_pos_atol
    if tolerance is None:
        pytest.skip(f"{name}: {regression_cases.case(name).fps_exempt}")
    snapshots = []
    for fps in (30, 60):
        scene = regression_cases.build(name, fps=fps).scene
        for _ in range(round(AT_SECONDS * fps)):
            scene.advance()
        snapshots.append(scene.snapshot())
    report = fx.compare(snapshots[0], snapshots[1], atol=tolerance)
    for pool in report.pools:
        assert not pool.only_in_a and not pool.only_in_b, f"{pool.name}: not the same particles\n{report}"
        position = next(c for c in pool.columns if c.column == "pos")
        assert position.count == 0, f"{pool.name}: positions part by {position.max_abs:.3g} m\n{report}"
    assert sum(pool.compared for pool in report.pools) > 100
