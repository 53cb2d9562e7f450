"""`fx bench strands`: fx.FollowTheLeader's ms per frame against a plain hand-written follow-the-leader
kernel over the same strands (target: at most STRANDS_TARGET x the plain kernel, bending on).

The strands hang from still roots along +z, under gravity and linear drag, 30 fps; the plain kernel does
what the solver does without bending and without the head: predict, follow the leader, correct the
velocities. The three are timed in turn, repeat after repeat (the machine's load moves all three alike),
after one untimed frame each (compiling); medians are printed, with the largest relative stretch.
"""

import statistics
import time

import numpy as np
import taichi as ti

STRANDS_TARGET = 1.5
FPS, FRAMES, LENGTH, MASS, DRAG_PER_MASS, CORRECTION = 30.0, 10, 0.3, 1e-5, 4.0, 0.9


def add_arguments(parser, count) -> None:
    parser.add_argument("--strands", type=count, default=10_000, help="strands (default 10000)")
    parser.add_argument("--nodes", type=count, default=32, help="nodes a strand (default 32)")
    parser.add_argument("--repeats", type=count, default=5, help="timed runs of each (default 5)")


@ti.kernel
def plain_frame(
    x: ti.template(), v: ti.template(), strands: ti.i32, nodes: ti.i32, substeps: ti.i32, h: ti.f32, length: ti.f32
):
    """Gravity and linear drag, follow the leader, the velocity correction; roots still (m, s)."""
    for strand in range(strands):
        first = strand * nodes
        for _ in range(substeps):
            leader = x[first]
            prev_p, prev_x = leader, leader
            for j in range(1, nodes):
                i = first + j
                xi, vi = x[i], v[i]
                q = xi + h * vi + h * h * (ti.Vector([0.0, -9.81, 0.0]) - DRAG_PER_MASS * vi)
                p = leader + length * (q - leader).normalized()
                d = p - q
                if j > 1:
                    v[i - 1] = (prev_p - prev_x - CORRECTION * d) / h
                    x[i - 1] = prev_p
                prev_p, prev_x, leader = p, xi, p
            i = first + nodes - 1
            v[i] = (prev_p - prev_x) / h
            x[i] = prev_p


def _start(strands: int, nodes: int):
    segment = LENGTH / (nodes - 1)
    k = np.arange(nodes)
    roots = np.stack([np.arange(strands) * 0.001, np.zeros(strands), np.zeros(strands)], -1)
    pos = roots[:, None, :] + k[None, :, None] * segment * np.array([0.0, 0.0, 1.0])
    return pos.reshape(-1, 3), np.tile(k == 0, strands), segment


def _ms_per_frame(step) -> float:
    ti.sync()
    began = time.perf_counter()
    for _ in range(FRAMES):
        step()
    ti.sync()
    return (time.perf_counter() - began) / FRAMES * 1e3


def _stretch(pos, strands: int, nodes: int, segment: float) -> float:
    lengths = np.linalg.norm(np.diff(pos.reshape(strands, nodes, 3), axis=1), axis=-1)
    return float(np.abs(lengths / segment - 1).max())


def run(args) -> int:
    import fx

    fx.init()
    strands, nodes = args.strands, args.nodes
    pos, pinned, segment = _start(strands, nodes)
    cases = {}
    for label, rigidity in (("fx.FollowTheLeader, no bend", 0.0), ("fx.FollowTheLeader, bend", 1e-9)):
        pool = fx.Particles(strands * nodes, name="strands")
        pool.add(pos=pos, mass=MASS, pinned=pinned)
        solver = fx.FollowTheLeader(nodes, segment, rigidity=rigidity, sphere=(0.1, (0.0, -1.0, 0.0)))
        sim = fx.strand_simulation(pool, [fx.Gravity(), fx.Drag(DRAG_PER_MASS * MASS)], solver, 1.0 / FPS)
        cases[label] = (sim.step, lambda pool=pool: pool.state()["pos"], sim.substeps)
    substeps = cases["fx.FollowTheLeader, no bend"][2]
    x, v = ti.Vector.field(3, ti.f32, strands * nodes), ti.Vector.field(3, ti.f32, strands * nodes)
    x.from_numpy(pos.astype(np.float32))
    h = 1.0 / FPS / substeps
    cases["plain FTL kernel"] = (lambda: plain_frame(x, v, strands, nodes, substeps, h, segment), x.to_numpy, substeps)
    for step, _, _ in cases.values():
        step()  # compiles
    times = {label: [] for label in cases}
    for _ in range(args.repeats):
        for label, (step, _, _) in cases.items():
            times[label].append(_ms_per_frame(step))
    plain = statistics.median(times["plain FTL kernel"])
    print(
        f"{strands} strands x {nodes} nodes, {FPS:g} fps, {substeps} substeps, medians of {args.repeats} runs of "
        f"{FRAMES} frames, {ti.cfg.cpu_max_num_threads} threads (target: bend within {STRANDS_TARGET}x of plain)"
    )
    for label, (_, positions, _) in cases.items():
        ms = statistics.median(times[label])
        worst = _stretch(positions(), strands, nodes, segment)
        print(f"  {label:30s} {ms:7.2f} ms/frame  {ms / plain:4.2f}x plain  largest stretch {worst:.2g}")
    bend = statistics.median(times["fx.FollowTheLeader, bend"]) / plain
    print(f"  bend: {bend:.2f}x the plain kernel: {'met' if bend <= STRANDS_TARGET else 'NOT met'}")
    return 0
