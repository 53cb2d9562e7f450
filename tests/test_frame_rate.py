"""Frame-rate independence: a preset simulated at 30 and at 60 fps agrees at common times.

Physics is in SI units with every rate per second, emitters give each particle its own birth
time within the frame and fly it from there (fx.emitters.Flight), deaths are found at the exact
time age reaches life, and sub-emitters fire in the order deaths happened. So the same particles
(matched by id) exist at both frame rates, and they differ only by the integrators' step error.

Tolerances (position, m) are about 3x what was measured at 2 s (2026-12-14): fireworks 6e-5
(Exponential is exact; what is left is float32), rain 9.7e-3 (the gusting wind is sampled once
a step), dust 1.9e-3 (symplectic Euler on curl noise), hair 1.5e-3 (symplectic Euler, the head's
path is piecewise linear per frame). Confetti is not held to this: its flakes tumble (torque-free
precession about the plate's intermediate axis is unstable), and from birth to the end of their
first frame they fly without that tumble, so the two frame rates part by 0.3 m at 1 s.
"""

import pytest

import effects
import fx
from regression_cases import CASES, SEED

POSITION_TOLERANCE = {"fireworks": 2e-4, "rain": 3e-2, "dust": 1e-2, "hair": 4e-3}
AT_SECONDS = 2.0


@pytest.mark.parametrize("name", sorted(POSITION_TOLERANCE))
def test_thirty_and_sixty_fps_agree_at_common_times(name):
    params, _ = CASES[name]
    snapshots = []
    for fps in (30, 60):
        scene = effects.build(name, params, seed=SEED, fps=fps)
        for _ in range(round(AT_SECONDS * fps)):
            scene.advance()
        snapshots.append(scene.snapshot())
    report = fx.compare(snapshots[0], snapshots[1], atol=POSITION_TOLERANCE[name])
    for pool in report.pools:
        assert not pool.only_in_a and not pool.only_in_b, f"{pool.name}: not the same particles\n{report}"
        position = next(c for c in pool.columns if c.column == "pos")
        assert position.count == 0, f"{pool.name}: positions part by {position.max_abs:.3g} m\n{report}"
    assert sum(pool.compared for pool in report.pools) > 100
