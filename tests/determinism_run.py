"""Print a digest of a final state, with a given thread count (used by test_determinism.py).

A process holds one Taichi runtime, and with it one thread count, so each run is a subprocess.
Usage: python determinism_run.py THREADS             a spring-and-flow scene of 10,000 particles
       python determinism_run.py THREADS SEED [SEED]  every preset's regression case, a line each
"""

import hashlib
import sys

import numpy as np

import fx


def spring_scene_state() -> dict:
    rng = np.random.default_rng(5)
    n = 10000  # above fx.state.SERIAL_BELOW, so the loops really run in parallel
    p = fx.Particles(capacity=n)
    p.add(
        pos=rng.normal(size=(n, 3)), vel=rng.normal(size=(n, 3)), mass=rng.uniform(0.5, 2, n), pinned=np.arange(n) < 10
    )
    pairs = np.stack([rng.integers(0, n, 20000), rng.integers(0, n, 20000)], axis=1)
    pairs = pairs[pairs[:, 0] != pairs[:, 1]]
    forces = [
        fx.Gravity(),
        fx.Springs(pairs, rest=0.5, ks=5.0, kd=0.1),
        fx.CurlNoise(amplitude=2.0, seed=3),
        fx.Drag(0.05),
        fx.PlaneWall(point=(0, -3, 0), stiffness=500.0),
    ]
    sim = fx.Simulation(p, forces=forces, integrator=fx.RK4(), dt=1 / 30)
    sim.run(20)
    return sim.state()


def preset_states(name: str, seed: int) -> list:
    import regression_cases

    scene = regression_cases.build(name, seed=seed).scene
    for _ in range(max(regression_cases.case(name).frames)):
        scene.advance()
    return [pool.live() for pool in scene.snapshot().pools.values()]


def digest(states) -> str:
    h = hashlib.sha256()
    for state in states:
        for key in sorted(state):
            h.update(key.encode())
            h.update(np.ascontiguousarray(state[key]).tobytes())
    return h.hexdigest()


def main(argv) -> None:
    fx.init(threads=int(argv[0]))
    from fx import state

    state.SERIAL_BELOW = 0  # small pools too run their loops on every thread, as large ones do
    if len(argv) == 1:
        print(digest([spring_scene_state()]))
        return
    import effects

    for seed in argv[1:]:
        for name in effects.names():
            print(f"{name} {seed} {digest(preset_states(name, int(seed)))}")


if __name__ == "__main__":
    main(sys.argv[1:])
