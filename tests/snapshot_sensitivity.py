"""How far one float32 ulp moves each regression case: the basis of the tolerances every preset
declares (PRESET.regression). Usage: python tests/snapshot_sensitivity.py"""

import numpy as np
import regression_cases

import effects
import fx


def nudge_positions(scene) -> None:
    for sim in scene.simulations:
        pool = sim.particles
        state = pool.state()
        if len(state["id"]):
            up = np.nextafter(state["pos"].astype(np.float32), np.float32(np.inf))
            pool.update(pool.slots_of(state["id"]), pos=up)


def main() -> None:
    for name in effects.names():
        frames = regression_cases.case(name).frames
        a, b = regression_cases.build(name).scene, regression_cases.build(name).scene
        start = frames[0] // 2
        for _ in range(start):
            a.advance()
            b.advance()
        nudge_positions(b)
        for frame in range(start + 1, max(frames) + 1):
            a.advance()
            b.advance()
            if frame in frames:
                report = fx.compare(a.snapshot(), b.snapshot())
                worst = {
                    column: max((c.max_abs for p in report.pools for c in p.columns if c.column == column), default=0.0)
                    for column in ("pos", "vel", "age", "life")
                }
                print(f"{name:10s} frame {frame:3d}  " + "  ".join(f"{k} {v:.2g}" for k, v in worst.items()))


if __name__ == "__main__":
    main()
