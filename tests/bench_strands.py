"""ms per frame of fx.FollowTheLeader against a plain hand-written follow-the-leader kernel over the
same strands (issue 17: at most 1.5x). Run: .venv/bin/python tests/bench_strands.py [strands nodes]"""

import sys
import time

import numpy as np
import taichi as ti

import fx

STRANDS, NODES = (int(a) for a in sys.argv[1:3]) if len(sys.argv) > 2 else (10_000, 32)
FPS, FRAMES, LENGTH, MASS = 30.0, 20, 0.3, 1e-5
fx.init()


def start():
    segment = LENGTH / (NODES - 1)
    k = np.arange(NODES)
    roots = np.stack([np.arange(STRANDS) * 0.001, np.zeros(STRANDS), np.zeros(STRANDS)], -1)
    pos = roots[:, None, :] + k[None, :, None] * segment * np.array([0.0, 0.0, 1.0])
    return pos.reshape(-1, 3), np.tile(k == 0, STRANDS), segment


x_plain = ti.Vector.field(3, ti.f32, STRANDS * NODES)
v_plain = ti.Vector.field(3, ti.f32, STRANDS * NODES)


@ti.kernel
def plain_frame(substeps: ti.i32, h: ti.f32, length: ti.f32, s: ti.f32, drag: ti.f32):
    """Gravity and linear drag, follow the leader, the velocity correction; roots still."""
    for strand in range(STRANDS):
        first = strand * NODES
        for _ in range(substeps):
            leader = x_plain[first]
            prev_p = leader
            prev_x = leader
            for j in range(1, NODES):
                i = first + j
                x, v = x_plain[i], v_plain[i]
                q = x + h * v + h * h * (ti.Vector([0.0, -9.81, 0.0]) - drag * v)
                p = leader + length * (q - leader).normalized()
                d = p - q
                if j > 1:
                    v_plain[i - 1] = (prev_p - prev_x - s * d) / h
                    x_plain[i - 1] = prev_p
                prev_p, prev_x, leader = p, x, p
            i = first + NODES - 1
            v_plain[i] = (prev_p - prev_x) / h
            x_plain[i] = prev_p


def timed(step, sync):
    step()
    sync()
    began = time.perf_counter()
    for _ in range(FRAMES):
        step()
    sync()
    return (time.perf_counter() - began) / FRAMES * 1e3


def stretch(pos, segment):
    return np.abs(np.linalg.norm(np.diff(pos.reshape(STRANDS, NODES, 3), axis=1), axis=-1) / segment - 1).max()


def main():
    pos, pinned, segment = start()
    results = {}
    for label, rigidity in (("fx.FollowTheLeader, no bend", 0.0), ("fx.FollowTheLeader, bend", 1e-9)):
        pool = fx.Particles(STRANDS * NODES, name="strands")
        pool.add(pos=pos, mass=MASS, pinned=pinned)
        solver = fx.FollowTheLeader(NODES, segment, rigidity=rigidity, sphere=(0.1, (0.0, -1.0, 0.0)))
        sim = fx.strand_simulation(pool, [fx.Gravity(), fx.Drag(4.0 * MASS)], solver, 1.0 / FPS)
        results[label] = (timed(sim.step, ti.sync), sim.substeps, stretch(pool.state()["pos"], segment))
    x_plain.from_numpy(pos.astype(np.float32))
    v_plain.fill(0.0)
    substeps = results["fx.FollowTheLeader, no bend"][1]
    h = 1.0 / FPS / substeps
    ms = timed(lambda: plain_frame(substeps, h, segment, 0.9, 4.0), ti.sync)
    results["plain FTL kernel"] = (ms, substeps, stretch(x_plain.to_numpy(), segment))
    plain = results["plain FTL kernel"][0]
    print(f"{STRANDS} strands x {NODES} nodes, {FPS:g} fps, {FRAMES} frames, {ti.cfg.cpu_max_num_threads} threads")
    for label, (ms, count, worst) in results.items():
        print(f"  {label:30s} {ms:7.2f} ms/frame  {count} substeps  {ms / plain:4.2f}x plain  stretch {worst:.2g}")


if __name__ == "__main__":
    main()
