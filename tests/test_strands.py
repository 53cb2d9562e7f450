"""The follow-the-leader strand solver (fx.strands): each test asserts a measured fact."""

import numpy as np

import effects
import fx
import render
from effects import hair as hair_preset
from fx import runtime

LENGTH, MASS = 0.3, 1e-3  # m, kg: the test strand (mass spread evenly over its nodes)


def strand(nodes, rigidity=0.0, fps=30.0, clamp=1, drag=0.0, sphere=None, s=0.9):
    """A horizontal strand along +x from the origin, `clamp` nodes pinned, and its simulation."""
    segment = LENGTH / (nodes - 1)
    pool = fx.Particles(nodes, name="strand")
    pos = np.zeros((nodes, 3))
    pos[:, 0] = np.arange(nodes) * segment
    pool.add(pos=pos, mass=MASS / nodes, pinned=np.arange(nodes) < clamp)
    solver = fx.FollowTheLeader(nodes, segment, rigidity=rigidity, velocity_correction=s, sphere=sphere)
    forces = [fx.Gravity()] + ([fx.Drag(drag * MASS / nodes)] if drag else [])
    return pool, fx.strand_simulation(pool, forces, solver, 1.0 / fps)


def stretch(pos, segment):
    return np.abs(np.linalg.norm(np.diff(pos, axis=0), axis=1) / segment - 1.0).max()


def test_a_whipping_release_keeps_every_segment_length_within_1e_5():
    pool, sim = strand(32)
    worst = 0.0
    for _ in range(45):
        sim.step()
        worst = max(worst, stretch(pool.state()["pos"], LENGTH / 31))
    assert worst < 1e-5  # measured 1.4e-6 in float32


def tip_path(nodes, frames=30):
    pool, sim = strand(nodes, rigidity=3e-4)
    path = []
    for _ in range(frames):
        sim.step()
        path.append(pool.state()["pos"][-1])
    return np.array(path)


def test_the_tip_trajectory_converges_with_resolution():
    reference = tip_path(128)
    errors = [np.abs(tip_path(n) - reference).max() for n in (16, 32, 64)]
    assert errors[0] > errors[1] > errors[2]  # measured 0.074, 0.045, 0.026 m
    assert errors[2] < 0.6 * errors[0]


def swinging_root(fps, seconds=1.0):
    """A strand whose root the test drives along a sine, as hair's roots are, each frame."""
    pool, sim = strand(24, rigidity=1e-6, fps=fps, drag=2.0)
    dt = 1.0 / fps

    def root(t):
        return np.array([[0.0, 0.0, 0.1 * np.sin(2 * np.pi * 1.5 * t)]])

    for k in range(int(round(seconds * fps))):
        start, end = root(k * dt), root((k + 1) * dt)
        pool.update([0], pos=start, vel=(end - start) / dt)
        sim.step()
    return sim, pool.state()["pos"]


def test_30_and_60_fps_agree_within_3_mm():
    slow_sim, slow = swinging_root(30)
    fast_sim, fast = swinging_root(60)
    assert (slow_sim.substeps, fast_sim.substeps) == (8, 4)  # the same substep, 1/240 s
    assert np.abs(slow[-1] - fast[-1]).max() < 3e-3  # m at the tip, of 0.23 m of motion; measured 1.6 mm


def sag(rigidity):
    pool, sim = strand(32, rigidity=rigidity, clamp=2, drag=20.0)
    sim.run(60)
    return -pool.state()["pos"][-1, 1]


def test_the_static_sag_falls_as_the_rigidity_rises_and_follows_the_cantilever_law():
    sags = [sag(ei) for ei in (1e-4, 1e-3, 1e-2)]
    assert sags[0] > sags[1] > sags[2] > 0.0
    # small deflection: w l^4 / (8 EI) with w = m g / L; the clamp (nodes 0 and 1 pinned) holds the
    # tangent of segment 0-1, so the cantilever starts at its middle: l = 30.5 L
    segment = LENGTH / 31
    w = MASS / 32 * 9.81 / segment
    law = w * (30.5 * segment) ** 4 / (8 * 1e-2)
    assert abs(sags[2] / law - 1.0) < 0.06  # measured +4.4 % (the tip node carries a whole node's weight)


def test_roots_track_a_fast_head_and_no_node_goes_into_it():
    radius, nodes, count = 0.1, 12, 16
    segment = 0.2 / (nodes - 1)
    rng = np.random.default_rng(1)
    scalp = rng.normal(size=(count, 3))
    scalp /= np.linalg.norm(scalp, axis=1, keepdims=True)
    center = np.zeros(3)
    k = np.arange(nodes)
    pos = center + scalp[:, None, :] * (radius + k[None, :, None] * segment)
    pool = fx.Particles(count * nodes, name="strands")
    pool.add(pos=pos.reshape(-1, 3), mass=1e-5, pinned=np.tile(k == 0, count))
    solver = fx.FollowTheLeader(nodes, segment, rigidity=1e-7, sphere=(radius, center))
    dt = 1.0 / 30.0
    sim = fx.strand_simulation(pool, [fx.Gravity()], solver, dt)

    def head(t):  # 0.3 m at 3 Hz: up to 5.7 m/s
        return np.array([0.3 * np.sin(2 * np.pi * 3 * t), 0.0, 0.0])

    roots = np.arange(count) * nodes
    deepest, worst_root = 0.0, 0.0
    for f in range(45):
        c0, c1 = head(f * dt), head((f + 1) * dt)
        pool.update(roots, pos=c0 + radius * scalp, vel=np.tile((c1 - c0) / dt, (count, 1)))
        solver.move_sphere(c0, (c1 - c0) / dt, sim.time)
        sim.step()
        x = pool.state()["pos"]
        worst_root = max(worst_root, np.abs(x[roots] - (c1 + radius * scalp)).max())
        free = np.delete(np.arange(count * nodes), roots)
        deepest = max(deepest, radius - np.linalg.norm(x[free] - c1, axis=1).min())
    assert worst_root < 1e-5  # the kinematic roots land where the head puts them (float32 sums)
    assert deepest < 1e-5  # m: float32 rounding at 0.1 m from the centre (measured below)


def run_hair(frames, seed=0):
    effect = effects.build("hair", {"strands.solver": "ftl", "strands.count": 8}, seed=seed)
    for _ in range(frames):
        effect.scene.advance()
    return effect


def test_a_snapshot_resumes_bit_for_bit_and_two_runs_are_the_same_bits():
    first = run_hair(6)
    snap = first.scene.snapshot()
    for _ in range(6):
        first.scene.advance()
    second = run_hair(12)
    fx.compare(first.scene.snapshot(), second.scene.snapshot()).assert_equal()
    resumed = run_hair(0)
    resumed.scene.restore(snap)
    for _ in range(6):
        resumed.scene.advance()
    fx.compare(first.scene.snapshot(), resumed.scene.snapshot()).assert_equal()


def test_hair_on_ftl_renders_strands_and_retunes_without_compiling():
    effect = run_hair(3)
    image = render.renderer_for(96, 72).render(effect.scene, effect.view).copy()
    bald = effects.build("hair", {"strands.solver": "ftl", "strands.count": 1})
    without = render.renderer_for(96, 72).render(bald.scene, bald.view).astype(int)
    assert np.count_nonzero(np.abs(image.astype(int) - without).max(axis=-1) > 20) > 40  # the strands' pixels
    before = runtime.kernels_compiled()
    effect.retune({"strands.rigidity": 5e-6, "strands.velocity_correction": 0.8, "strands.length": 0.3})
    for _ in range(2):
        effect.scene.advance()
    assert runtime.kernels_compiled() == before


def test_the_hair_strands_stay_inextensible():
    effect = run_hair(20)
    x = effect.scene.pools()["hair"].state()["pos"].reshape(8, 24, 3)
    segment = 0.26 / 23
    assert max(stretch(s, segment) for s in x) < 1e-5


def reference_substeps(x, v, inv_m, h, substeps, segment, rigidity, tau, s, c):
    """The module docstring's substep in float64 numpy: predict (gravity, drag -c v, the bend), follow
    the leader, the velocity correction; no sphere."""
    x, v = x.astype(np.float64), v.astype(np.float64)
    nodes, free = len(x), inv_m > 0
    g = np.array([0.0, -9.81, 0.0])
    for _ in range(substeps):
        bx, bv = np.zeros_like(x), np.zeros_like(v)  # b_k, 0 outside 1 .. nodes - 2
        bx[1:-1], bv[1:-1] = x[:-2] - 2 * x[1:-1] + x[2:], v[:-2] - 2 * v[1:-1] + v[2:]
        pad = np.zeros((1, 3))
        lap_x = np.concatenate([pad, bx[:-1]]) - 2 * bx + np.concatenate([bx[1:], pad])
        lap_v = np.concatenate([pad, bv[:-1]]) - 2 * bv + np.concatenate([bv[1:], pad])
        f_bend = -(rigidity / segment**3) * (lap_x + tau * lap_v)
        a = g + inv_m[:, None] * (-c * v + f_bend)
        p = x + h * v + np.where(free[:, None], h * h * a, 0.0)
        d = np.zeros_like(x)
        for j in range(1, nodes):
            if free[j]:
                r = p[j] - p[j - 1]
                moved = p[j - 1] + segment * r / np.linalg.norm(r)
                d[j], p[j] = moved - p[j], moved
        d_next = np.concatenate([d[1:], pad])
        v = np.where(free[:, None], (p - x) / h - s * d_next / h, v)
        x = p
    return x, v


def test_the_walk_is_the_documented_substep_with_bend_and_its_damping_at_every_node():
    nodes, rigidity, tau, s, c = 12, 1e-5, 0.002, 0.8, 2e-4
    segment = LENGTH / (nodes - 1)
    rng = np.random.default_rng(4)
    pos = np.zeros((nodes, 3))
    pos[:, 0] = np.arange(nodes) * segment
    pos[2:] += 0.2 * segment * rng.normal(size=(nodes - 2, 3))  # bent: every curvature term counts
    vel = rng.normal(size=(nodes, 3)) * (np.arange(nodes) >= 2)[:, None]
    pinned = np.arange(nodes) < 2  # a clamped root
    pinned[6] = True  # and a pinned node inside the strand
    pool = fx.Particles(nodes, name="strand")
    pool.add(pos=pos, vel=vel, mass=MASS / nodes, pinned=pinned)
    solver = fx.FollowTheLeader(nodes, segment, rigidity=rigidity, bend_damping=tau, velocity_correction=s)
    sim = fx.strand_simulation(pool, [fx.Gravity(), fx.Drag(c)], solver, 1.0 / 30.0)
    state = pool.state()
    x0, v0, inv_m = state["pos"], state["vel"], np.where(state["pinned"], 0.0, nodes / MASS)
    sim.step()
    h = sim.dt / sim.substeps
    x, v = reference_substeps(x0, v0, inv_m, h, sim.substeps, segment, rigidity, tau, s, c)
    got = pool.state()
    assert np.abs(got["pos"] - x).max() < 1e-6  # m; measured 6e-8 in float32
    assert np.abs(got["vel"] - v).max() < 1e-4  # m/s, of up to 4.6 m/s; measured 1.1e-5


def test_hair_starts_combed_clear_of_the_head_in_whole_segments():
    params = effects.get("hair").params()
    scalp = hair_preset.scalp_directions(params, 0)
    center = hair_preset.head_pose(params.head, 0.0)[0]
    segment = params.strands.length / (params.strands.nodes - 1)
    x = hair_preset.combed(
        hair_preset.roots(params, scalp, 0.0), center, params.head.radius + 0.01, params.strands.nodes, segment
    )
    lengths = np.linalg.norm(np.diff(x, axis=1), axis=2)
    assert np.abs(lengths / segment - 1.0).max() < 1e-12
    # outside the collider (radius + 6 mm) beyond the root; measured 7.2 mm clear at the least
    assert np.linalg.norm(x[:, 1:] - center, axis=2).min() > params.head.radius + 0.006
    assert (x[:, -1, 1] < x[:, 0, 1]).all()  # every tip below its root: combed down


def test_hairs_frame_0_is_settled():
    """The default groom after its pre-roll: no tip still whipping (strands started straight out from
    the scalp left a few at 6.5 m/s)."""
    effect = effects.build("hair")
    speeds = np.linalg.norm(effect.scene.pools()["hair"].state()["vel"], axis=1)
    assert speeds.max() < 1.0  # m/s; measured 0.22


def test_strand_nodes_that_die_leave_the_pool_s_books():
    """The solver's launch harvests the pool's deaths: nodes whose life runs out leave the pool's
    count and its state."""
    nodes = 12
    segment = LENGTH / (nodes - 1)
    pool = fx.Particles(nodes, name="mortal")
    pos = np.zeros((nodes, 3))
    pos[:, 0] = np.arange(nodes) * segment
    lives = np.where(np.arange(nodes) >= 8, 0.25, np.inf)  # the last four die after 0.25 s
    pool.add(pos=pos, mass=MASS / nodes, pinned=np.arange(nodes) < 1, life=lives)
    solver = fx.FollowTheLeader(nodes, segment, rigidity=0.0)
    sim = fx.strand_simulation(pool, [fx.Gravity()], solver, 1.0 / 30.0)
    sim.run(7)  # 0.233 s: all alive
    assert pool.count == nodes
    sim.run(2)  # 0.3 s: the four are gone, from the books and from the state
    assert pool.count == 8 and sorted(pool.state()["id"]) == list(range(8))
