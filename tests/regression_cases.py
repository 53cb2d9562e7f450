"""The preset regression cases, as every preset declares them in its descriptor (PRESET.regression:
a small variant, the frames its snapshots are checked at, the tolerances), shared by
test_regression.py, test_snapshot.py, test_frame_rate.py, test_determinism.py and
snapshot_sensitivity.py. A preset that declares none fails test_presets.py.

Tolerances are about 10x the spread one float32 ulp causes by the checked frame:
snapshot_sensitivity.py nudges every live position by one ulp halfway to the first checked frame
and reports the largest difference at each checked frame. A machine that rounds differently
(another CPU or compiler) then still passes, while any change of the method moves far more.
"""

import effects

TIME_TOLERANCE = 1e-5  # s: age and life are sums of the same steps


def case(name: str):
    """The preset's fx.Regression."""
    return effects.get(name).regression


def build(name: str, fps: float = 30.0, seed=None):
    """The preset's regression variant, built."""
    regression = case(name)
    return effects.build(name, regression.overrides, seed=regression.seed if seed is None else seed, fps=fps)


def tolerances(name: str, pools) -> dict:
    """Per-column tolerances for ndarrays_regression keys "pool.column"."""
    regression = case(name)
    out = {}
    for pool in pools:
        out[f"{pool}.pos"] = {"atol": regression.pos_atol, "rtol": 0}
        out[f"{pool}.vel"] = {"atol": regression.vel_atol, "rtol": 0}
        out[f"{pool}.age"] = out[f"{pool}.life"] = {"atol": TIME_TOLERANCE, "rtol": 0}
    return out
