"""Run a spring-and-flow scene with a given thread count and print a digest of its final state.

Used by test_determinism.py in subprocesses (a process holds one Taichi runtime, and with it one
thread count). Usage: python determinism_run.py THREADS
"""

import hashlib
import sys

import numpy as np

import fx


def main(threads: int) -> None:
    fx.init(threads=threads)
    rng = np.random.default_rng(5)
    n = 10000  # above fx.state.SERIAL_BELOW, so the loops really run in parallel
    p = fx.Particles(capacity=n)
    p.add(pos=rng.normal(size=(n, 3)), vel=rng.normal(size=(n, 3)), mass=rng.uniform(0.5, 2, n),
          pinned=np.arange(n) < 10)
    pairs = np.stack([rng.integers(0, n, 20000), rng.integers(0, n, 20000)], axis=1)
    pairs = pairs[pairs[:, 0] != pairs[:, 1]]
    forces = [fx.Gravity(), fx.Springs(pairs, rest=0.5, ks=5.0, kd=0.1), fx.CurlNoise(amplitude=2.0, seed=3),
              fx.Drag(0.05), fx.PlaneWall(point=(0, -3, 0), stiffness=500.0)]
    sim = fx.Simulation(p, forces=forces, integrator=fx.RK4(), dt=1 / 30)
    sim.run(20)
    state = sim.state()
    digest = hashlib.sha256()
    for name in ("id", "pos", "vel"):
        digest.update(np.ascontiguousarray(state[name]).tobytes())
    print(digest.hexdigest())


if __name__ == "__main__":
    main(int(sys.argv[1]))
