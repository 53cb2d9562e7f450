"""The preset regression cases: small variants of every preset, the frames their snapshots are
checked at, and the tolerances (shared by test_regression.py and snapshot_sensitivity.py).

Tolerances are about 10x the spread one float32 ulp causes: snapshot_sensitivity.py nudges every
live position by one ulp halfway to the first checked frame and reports the largest difference
at each checked frame (measured 2026-12-14 with the presets' defaults: fireworks, confetti,
rain, dust <= 4e-6 m and <= 1.2e-6 m/s, but confetti 4.2e-5 m/s at frame 45, its flakes being
on the floor's stiff penalty; hair 2.4e-4 m and 0.054 m/s at frame 25, because stiff springs
pass the nudge on as fast, tiny oscillations). A machine that rounds differently (another CPU or compiler)
then still passes, while any change of the method moves far more than that.
"""

CASES = {
    "fireworks": ({"burst.count": 60, "launch.salvos": 2}, (30, 60)),
    "confetti": ({"cannon.count": 40, "cannon.shots": 1}, (20, 45)),
    "rain": ({"drops.rate": 200.0}, (20, 50)),
    "dust": ({"motes.count": 150}, (20, 45)),
    "hair": ({"strands.count": 8}, (10, 25)),
}
SEED = 1

# (pos m, vel m/s) absolute tolerances; age and life (s) are sums of the same steps: 1e-5 s
TOLERANCE = {"fireworks": (1e-4, 1e-4), "confetti": (1e-4, 5e-4), "rain": (1e-4, 1e-4), "dust": (1e-4, 1e-4),
             "hair": (5e-3, 0.5)}
TIME_TOLERANCE = 1e-5


def tolerances(name: str, pools) -> dict:
    """Per-column tolerances for ndarrays_regression keys "pool.column"."""
    pos, vel = TOLERANCE[name]
    out = {}
    for pool in pools:
        out[f"{pool}.pos"] = {"atol": pos, "rtol": 0}
        out[f"{pool}.vel"] = {"atol": vel, "rtol": 0}
        out[f"{pool}.age"] = out[f"{pool}.life"] = {"atol": TIME_TOLERANCE, "rtol": 0}
    return out
