"""`fx bench strands --compare`: hair's two strand solvers on one physical strand, against an
independent fine reference: stretch, tip trajectory and cost.

The strand (SI units; y is up, the motion stays in the x-y plane):

    length l = 0.26 m (hair's StrandParams.length), linear density rho = 5e-4 kg/m (hair's node_mass
    1e-5 kg at its 14 nodes, 13 segments of 0.02 m), root fixed at the origin, released at rest
    along +x under gravity g = 9.81 m/s^2 (a swinging, whipping fall), linear air drag on every
    node f = -c m v with rate c = 4 1/s (hair's fx.Drag(4 * node_mass)), 1.5 s at 30 fps.

A model of N nodes has segments L = l / (N - 1) and node masses m = rho L (the root pinned).

The models:

    springs  hair's springs option at 14 nodes (its settings before the groom): stretch springs
             ks = 25 N/m between neighbours, bend springs kb = 2 N/m (rest 2 L) between every second
             node, dashpots kd = 6e-4 kg/s (bend: kd / 2), symplectic Euler at hair's automatic
             substeps, no head.
    ftl      fx.FollowTheLeader at rigidity EI (below) and velocity correction s (hair: 0.9), its
             default substep (1/240 s, more where the bend's bound asks).

EI, the mapping. A bend spring across two segments of length L meeting at hinge angle theta is
2 L cos(theta / 2) long, so it stores

    E_spring(theta) = 2 kb L^2 (1 - cos(theta / 2))^2 ~ kb L^2 theta^4 / 32   [J]

while the rod's discrete hinge (fx.strands, and the reference) stores E_rod = EI theta^2 / (2 L).
The springs' bending is quartic: their linear (small-angle) bending rigidity is zero, the chain is
limp where it is nearly straight. Equal energies at one hinge angle theta_ref give the secant

    EI(theta_ref) = 4 kb L^3 (1 - cos(theta_ref / 2))^2 / theta_ref^2 ~ kb L^3 theta_ref^2 / 16  [N m^2]

and this bench takes theta_ref = 0.2 rad: EI = 4.0e-8 N m^2 for hair's kb = 2 N/m, L = 0.02 m, used by
the ftl rows and the reference alike. That is the EI the spring strand behaves like in this fall:
against rigid 13-link chains of rigidity 0, EI / 2, EI, 2 EI and 4 EI (equal node masses, the
springs' own resolution) its tip's RMS distance is smallest, about 1 mm, near EI (printed; the fall's
hinge angles reach 0.37 rad, their RMS over nodes and frames is 0.06 rad). The bench also prints how
far the reference's tip moves when EI is zero, halved or doubled: the uncertainty the mapping leaves
on the rows. Hair's own ftl default, 5e-7 N m^2, is a 12 times stiffer strand.

The reference (no part of either solver): a planar chain of n rigid links of length a = l / n (exactly
inextensible), in generalised coordinates, the links' absolute angles phi_i (i = 0 .. n - 1, from
+x), node k = 1 .. n at x_k = sum_{i<k} a e_i, e_i = (cos phi_i, sin phi_i), masses m_k = rho a (the
tip rho a / 2: the trapezoid lumping of a uniform rod, which makes it converge at second order in
1 / n), hinge springs of stiffness EI / a at nodes 1 .. n - 1 (the bend energy EI / (2 a) sum theta_k^2,
theta_k = phi_k - phi_{k-1}; the root is a free hinge, as in both models) and the drag -c m_k v_k.
With tau_i = sum_{k>i} m_k (the mass outboard of link i) and mu_ij = tau_max(i,j), Lagrange's
equations are

    sum_j M_ij phi_j'' = -a^2 sum_j mu_ij sin(phi_i - phi_j) phi_j'^2 - g a tau_i cos phi_i + Q_i
                         - c sum_j M_ij phi_j'
    M_ij = a^2 mu_ij cos(phi_i - phi_j),   Q_i = -(EI / a) (theta_i - theta_{i+1}),  theta_0 = theta_n = 0

(Chain.lagrange_rate, O(n^3)). Chain.rate computes the same phi'' in O(n), from the link tensions
T_i: with n_i = (-sin phi_i, cos phi_i), the hinges' moments are shears Q_i / a across the massless
links, node k's force is F_k = m_k (g - c v_k) + (Q_{k-1} n_{k-1} - Q_k n_k) / a, its acceleration
A_k = (F_k - T_{k-1} e_{k-1} + T_k e_k) / m_k (T_n = 0, A_0 = 0), and the links keep their length,
e_i . (A_{i+1} - A_i) = -a phi_i'^2: a symmetric tridiagonal system for T (solved by elimination),
then phi_i'' = n_i . (A_{i+1} - A_i) / a. The two agree to rounding (the tests check it, and that
the energy is conserved without drag). It is integrated with classical RK4 in float64 at h = dt / k,
k = max(30, ceil(omega dt / 1.5)), omega^2 = 16 EI / (m_min a^3) + (2 / a)^2 10 g l (the bend's and
the chain's largest rates, tension up to 10 weights). The bench checks it by halving h, and by
n / 2, n and 2 n links (default n = 64).

The table: per model, the largest relative stretch | |x_{j+1} - x_j| / L - 1 | over every segment,
strand and frame; the tip's distance from the reference tip at the 45 frame times, RMS and max, in
mm, against the converged reference (the continuum strand: discretisation and solver error
together) and against a chain of the model's own resolution (N - 1 links, equal node masses m: the
solver's error alone); ms per frame for hair's 240 strands, medians of --repeats interleaved runs.
Its ftl rows run at hair's s = 0.9 and the default substep, and at s = 1 with a 16 times finer one
(1/3840 s). Two more tables, one strand each: ftl's tip error against s = 0.5, 0.9, 1 (with the
leftmost tip x, the backswing's reach: over-damped swings fall short of the reference's), and
against the substep, 1/240, 1/960 and 1/3840 s, at s = 0.9 and 1 (s < 1 does not converge as h
shrinks; s = 1 does, at first order).
"""

import math
import statistics
import time

import numpy as np

LENGTH = 0.26  # m, hair's StrandParams.length
NODES = 14  # the springs option's strand (240 x 14, as it ran before the groom): its node mass sets the density
SPRING_COUNT = 240  # strands timed
NODE_MASS = 1e-5  # kg, hair's StrandParams.node_mass
DENSITY = NODE_MASS / (LENGTH / (NODES - 1))  # kg/m, 5e-4
GRAVITY = 9.81  # m/s^2
DRAG_RATE = 4.0  # 1/s: fx.Drag(4 * node_mass)
FPS, FRAMES = 30.0, 45  # 1.5 s
THETA_REF = 0.2  # rad, the hinge angle the springs' EI is matched at
TIMED_FRAMES = 10  # frames a timed run
FTL_NODES = (14, 24, 32)
CORRECTIONS = (0.5, 0.9, 1.0)
FINE_NODES, FINE_STEP = (14, 24), 1.0 / 3840.0  # ftl at s = 1 and a 16 times finer substep
STEPS = (1.0 / 240.0, 1.0 / 960.0, 1.0 / 3840.0)  # s, ftl's max_step: its default, 4 and 16 times finer
MAPPING_CHECK = (0.0, 0.5, 1.0, 2.0, 4.0)  # the springs against own-resolution chains of these multiples of EI


def add_arguments(parser, count) -> None:
    """The comparison's options on `fx bench strands`' parser (its --repeats is shared)."""
    parser.add_argument(
        "--compare",
        action="store_true",
        help="instead: springs against follow-the-leader on one strand against a fine reference "
        "(stretch, tip error, ms per frame of hair's 240 strands; --repeats applies)",
    )
    parser.add_argument(
        "--links", type=count, default=64, help="--compare: the reference's links (default 64; checked at /2 and x2)"
    )


def spring_rigidity(bend: float, segment: float, theta: float = THETA_REF) -> float:
    """EI (N m^2) of the rod hinge EI theta^2 / (2 L) that stores what a bend spring of stiffness
    `bend` (N/m, rest 2 L) across two segments of L m stores at hinge angle theta (rad):
    4 kb L^3 (1 - cos(theta / 2))^2 / theta^2 (the module docstring)."""
    return 4.0 * bend * segment**3 * (1.0 - math.cos(0.5 * theta)) ** 2 / theta**2


# ---------------------------------------------------------------------------- the reference
class Chain:
    """The reference: a planar chain of `links` rigid links (module docstring), rigidity EI in N m^2
    (hinge stiffness EI / a), the tip node's mass `tip_mass` in units of rho a (0.5: the trapezoid
    lumping of a uniform rod; 1: equal node masses, as the models have), drag rate c in 1/s.
    A state y is (phi rad, phi' rad/s), 2 n numbers."""

    def __init__(self, links: int, rigidity: float, tip_mass: float = 0.5, drag: float = DRAG_RATE):
        self.links, self.rigidity, self.drag = links, rigidity, drag
        self.a = LENGTH / links
        self.mass = np.full(links, DENSITY * self.a)  # kg, nodes 1 .. n
        self.mass[-1] *= tip_mass
        self.inverse = 1.0 / self.mass
        self.diagonal = (-self.inverse - np.concatenate([[0.0], self.inverse[:-1]])).tolist()

    def substeps(self, fps: float = FPS) -> int:
        """RK4 steps per frame: max(30, ceil(omega dt / 1.5)) (module docstring)."""
        a = self.a
        omega2 = 16.0 * self.rigidity / (self.mass.min() * a**3) + (2.0 / a) ** 2 * 10.0 * GRAVITY * LENGTH
        return max(30, math.ceil(math.sqrt(omega2) / fps / 1.5))

    def rate(self, y: np.ndarray) -> np.ndarray:
        """y' = (phi', phi''), phi'' from the link tensions in O(n) (module docstring)."""
        n, a, inv = self.links, self.a, self.inverse
        phi, w = y[:n], y[n:]
        c, s = np.cos(phi), np.sin(phi)
        shear = np.zeros(n + 1)  # Q_i / a, N; Q_n = 0
        shear[1:n] = np.diff(phi)
        shear[:n] -= shear[1:]
        shear *= -self.rigidity / a**2
        sine_shear, cosine_shear = shear[:n] * s, shear[:n] * c
        # F_k / m_k, m/s^2: gravity, drag (v_k = a sum_{i<k} phi_i' n_i), the shears of links k - 1 and k
        ax = (a * self.drag) * np.cumsum(w * s) - sine_shear * inv
        ay = -GRAVITY - (a * self.drag) * np.cumsum(w * c) + cosine_shear * inv
        ax[:-1] += sine_shear[1:] * inv[:-1]
        ay[:-1] -= cosine_shear[1:] * inv[:-1]
        # the tensions: T_{i-1} (e_i . e_{i-1}) / m_i - T_i (1 / m_{i+1} + 1 / m_i) + T_{i+1} (e_i . e_{i+1}) / m_{i+1}
        # = -a phi_i'^2 - e_i . F_{i+1} / m_{i+1} + e_i . F_i / m_i  (node i + 1 is index i here)
        off = ((c[:-1] * c[1:] + s[:-1] * s[1:]) * inv[:-1]).tolist()
        rhs = -a * w * w - (c * ax + s * ay)
        rhs[1:] += c[1:] * ax[:-1] + s[1:] * ay[:-1]
        tension = _symmetric_tridiagonal(self.diagonal, off, rhs.tolist())
        ax -= tension * c * inv
        ay -= tension * s * inv
        ax[:-1] += tension[1:] * c[1:] * inv[:-1]
        ay[:-1] += tension[1:] * s[1:] * inv[:-1]
        ax[1:] -= ax[:-1].copy()  # A_{i+1} - A_i
        ay[1:] -= ay[:-1].copy()
        return np.concatenate([w, (c * ay - s * ax) / a])

    def lagrange_rate(self, y: np.ndarray) -> np.ndarray:
        """y' from Lagrange's equations, M phi'' = ... solved densely in O(n^3): rate()'s check."""
        n, a = self.links, self.a
        phi, w = y[:n], y[n:]
        tau = np.cumsum(self.mass[::-1])[::-1]  # tau_i = sum_{k > i} m_k: nodes i + 1 .. n
        index = np.arange(n)
        mu = tau[np.maximum(index[:, None], index[None, :])]
        c, s = np.cos(phi), np.sin(phi)
        w2 = w * w
        coriolis = s * (mu @ (c * w2)) - c * (mu @ (s * w2))  # sum_j mu_ij sin(phi_i - phi_j) phi_j'^2
        theta = np.zeros(n + 1)
        theta[1:n] = np.diff(phi)
        forces = -coriolis - (GRAVITY / a) * tau * c - self.rigidity / a**3 * (theta[:n] - theta[1:])  # / a^2
        mass_matrix = (np.outer(c, c) + np.outer(s, s)) * mu  # M / a^2
        return np.concatenate([w, np.linalg.solve(mass_matrix, forces) - self.drag * w])

    def run(self, frames: int = FRAMES, fps: float = FPS, substeps: int | None = None) -> np.ndarray:
        """(frames, 2 n): the state at the end of each frame from rest along +x (phi = 0), RK4 at
        `substeps` steps a frame (default substeps())."""
        k = substeps or self.substeps(fps)
        h = 1.0 / fps / k
        y = np.zeros(2 * self.links)
        states = np.empty((frames, 2 * self.links))
        for frame in range(frames):
            for _ in range(k):
                k1 = self.rate(y)
                k2 = self.rate(y + 0.5 * h * k1)
                k3 = self.rate(y + 0.5 * h * k2)
                k4 = self.rate(y + h * k3)
                y = y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            states[frame] = y
        return states

    def tips(self, states: np.ndarray) -> np.ndarray:
        """(frames, 2) m: the tip x_n = a sum_i (cos phi_i, sin phi_i) at each state."""
        phi = states[:, : self.links]
        return self.a * np.stack([np.cos(phi).sum(axis=1), np.sin(phi).sum(axis=1)], axis=1)

    def energy(self, states: np.ndarray) -> np.ndarray:
        """(frames,) J: sum_k m_k (|v_k|^2 / 2 + g y_k) + EI / (2 a) sum_k theta_k^2 at each state
        (0 at the start; constant when drag = 0, falling with drag)."""
        n, a, mass = self.links, self.a, self.mass
        phi, w = states[:, :n], states[:, n:]
        velocity = a * np.cumsum(np.stack([-np.sin(phi) * w, np.cos(phi) * w], axis=-1), axis=1)
        height = a * np.cumsum(np.sin(phi), axis=1)
        kinetic = 0.5 * (mass * (velocity**2).sum(axis=-1)).sum(axis=1)
        bend = 0.5 * self.rigidity / a * (np.diff(phi, axis=1) ** 2).sum(axis=1)
        return kinetic + GRAVITY * (mass * height).sum(axis=1) + bend


def _symmetric_tridiagonal(diagonal: list, off: list, rhs: list) -> np.ndarray:
    """x of the symmetric tridiagonal system diagonal_i x_i + off_{i-1} x_{i-1} + off_i x_{i+1} = rhs_i
    (Thomas' elimination; the tension system is definite, no pivoting needed)."""
    n = len(diagonal)
    ratio, x = [0.0] * n, [0.0] * n
    pivot = diagonal[0]
    x[0] = rhs[0] / pivot
    for i in range(1, n):
        ratio[i - 1] = off[i - 1] / pivot
        pivot = diagonal[i] - off[i - 1] * ratio[i - 1]
        x[i] = (rhs[i] - off[i - 1] * x[i - 1]) / pivot
    for i in range(n - 2, -1, -1):
        x[i] -= ratio[i] * x[i + 1]
    return np.array(x)


def pendulum_tips(links: int, rigidity: float, tip_mass: float = 0.5, substeps: int | None = None) -> np.ndarray:
    """(FRAMES, 2) m: the reference chain's tip after each frame (Chain's arguments)."""
    chain = Chain(links, rigidity, tip_mass)
    return chain.tips(chain.run(substeps=substeps))


def tip_error(tips: np.ndarray, reference: np.ndarray) -> tuple[float, float]:
    """(RMS, max) over frames of the tip's distance from the reference's, in mm."""
    distance = np.linalg.norm(np.asarray(tips)[:, :2] - reference, axis=1) * 1e3
    return float(np.sqrt(np.mean(distance**2))), float(distance.max())


# ---------------------------------------------------------------------------- the models
def strand_pool(nodes: int, count: int):
    """(pool, segment m): `count` strands of `nodes` nodes along +x from roots 1 cm apart in z,
    node mass rho L, roots pinned."""
    import fx

    segment = LENGTH / (nodes - 1)
    k = np.arange(nodes)
    pos = np.zeros((count, nodes, 3))
    pos[:, :, 0] = k * segment
    pos[:, :, 2] = 0.01 * np.arange(count)[:, None]
    pool = fx.Particles(count * nodes, name="strands")
    pool.add(pos=pos.reshape(-1, 3), mass=DENSITY * segment, pinned=np.tile(k == 0, count))
    return pool, segment


def spring_simulation(nodes: int, count: int, params=None):
    """(simulation, pool, segment): hair's spring strands (its stretch and bend springs, drag and
    accuracy choice, as effects.hair builds them, without the head) at StrandParams `params`."""
    import fx
    from effects import hair

    st = params or hair.StrandParams(solver="springs", count=SPRING_COUNT, nodes=NODES)
    pool, segment = strand_pool(nodes, count)
    base = (np.arange(count) * nodes)[:, None]
    k = np.arange(nodes)
    stretch = fx.Springs(
        np.stack([base + k[:-1], base + k[1:]], -1).reshape(-1, 2), rest=segment, ks=st.stiffness, kd=st.damping
    )
    bend = fx.Springs(
        np.stack([base + k[:-2], base + k[2:]], -1).reshape(-1, 2), rest=2 * segment, ks=st.bend, kd=0.5 * st.damping
    )
    forces = [fx.Gravity(), stretch, fx.Drag(DRAG_RATE * DENSITY * segment), bend]
    return hair.ACCURACY.simulation(pool, forces, 1.0 / FPS), pool, segment


def ftl_simulation(nodes: int, count: int, rigidity: float, correction: float = 0.9, max_step: float = 1.0 / 240.0):
    """(simulation, pool, segment): fx.FollowTheLeader strands under gravity and drag (max_step: s,
    its longest substep; 1/240 is its default)."""
    import fx

    pool, segment = strand_pool(nodes, count)
    solver = fx.FollowTheLeader(nodes, segment, rigidity=rigidity, velocity_correction=correction, max_step=max_step)
    forces = [fx.Gravity(), fx.Drag(DRAG_RATE * DENSITY * segment)]
    return fx.strand_simulation(pool, forces, solver, 1.0 / FPS), pool, segment


def trajectory(sim, pool, nodes: int, segment: float, frames: int = FRAMES):
    """((frames, 2) m, the first strand's tip (x, y) after each frame; the largest relative stretch
    over every segment of every strand at every frame)."""
    tips, worst = [], 0.0
    for _ in range(frames):
        sim.step()
        pos = pool.state()["pos"].reshape(-1, nodes, 3)
        tips.append(pos[0, -1, :2].astype(np.float64))
        lengths = np.linalg.norm(np.diff(pos.astype(np.float64), axis=1), axis=-1)
        worst = max(worst, float(np.abs(lengths / segment - 1.0).max()))
    return np.array(tips), worst


def _ms_per_frame(sim) -> float:
    import taichi as ti

    ti.sync()
    began = time.perf_counter()
    for _ in range(TIMED_FRAMES):
        sim.step()
    ti.sync()
    return (time.perf_counter() - began) / TIMED_FRAMES * 1e3


def _pair(error, digits: int = 1) -> str:
    return f"{error[0]:.{digits}f}/{error[1]:.{digits}f}"


def run(args) -> int:
    import taichi as ti

    import fx
    from effects import hair

    fx.init()
    params = hair.StrandParams(solver="springs", count=SPRING_COUNT, nodes=NODES)  # the springs option's classic set
    count, links, half = params.count, args.links, max(2, args.links // 2)
    rigidity = spring_rigidity(params.bend, LENGTH / (params.nodes - 1))
    began = time.perf_counter()

    # the reference and its checks
    reference = pendulum_tips(links, rigidity)
    coarse, fine = pendulum_tips(half, rigidity), pendulum_tips(2 * links, rigidity)
    halved = pendulum_tips(half, rigidity, substeps=2 * Chain(half, rigidity).substeps())
    sensitivity = {f"{f:g} EI": pendulum_tips(half, f * rigidity) for f in (0.0, 0.5, 2.0)}
    chains = {f: pendulum_tips(params.nodes - 1, f * rigidity, tip_mass=1.0) for f in MAPPING_CHECK}

    # the models: hair's 240 strands each, accuracy from the start, then timed in turn
    s = params.velocity_correction
    nodes = params.nodes
    builders = {f"springs, {nodes} nodes": (nodes, lambda: spring_simulation(nodes, count, params))}
    for nodes in FTL_NODES:
        builders[f"ftl, {nodes} nodes, s {s:g}"] = (nodes, lambda n=nodes: ftl_simulation(n, count, rigidity, s))
    for nodes in FINE_NODES:
        builders[f"ftl, {nodes} nodes, s 1, h 1/{1 / FINE_STEP:.0f}"] = (
            nodes,
            lambda n=nodes: ftl_simulation(n, count, rigidity, 1.0, FINE_STEP),
        )
    cases, rows, spring_tips = {}, {}, None
    for label, (nodes, build) in builders.items():
        sim, pool, segment = cases[label] = build()
        tips, worst = trajectory(sim, pool, nodes, segment)
        spring_tips = tips if spring_tips is None else spring_tips
        own = pendulum_tips(nodes - 1, rigidity, tip_mass=1.0)
        rows[label] = (sim.substeps, worst, tip_error(tips, reference), tip_error(tips, own))
    times = {label: [] for label in cases}
    for _ in range(args.repeats):
        for label, (sim, _, _) in cases.items():
            times[label].append(_ms_per_frame(sim))

    # the velocity correction and the substep, one strand each
    corrections, steps = {}, {}
    for nodes in FTL_NODES:
        for correction in CORRECTIONS:
            sim, pool, segment = ftl_simulation(nodes, 1, rigidity, correction)
            tips, _ = trajectory(sim, pool, nodes, segment)
            corrections[nodes, correction] = (tip_error(tips, reference), float(tips[:, 0].min()))
    for nodes in FINE_NODES:
        for correction in (s, 1.0):
            for step in STEPS:
                sim, pool, segment = ftl_simulation(nodes, 1, rigidity, correction, step)
                tips, _ = trajectory(sim, pool, nodes, segment)
                steps[nodes, correction, step] = (sim.substeps, tip_error(tips, reference))

    print(
        f"One strand: {LENGTH} m, {DENSITY:g} kg/m, root fixed, released horizontal at rest under gravity, drag "
        f"{DRAG_RATE:g}/s, {FRAMES} frames at {FPS:g} fps; EI = {rigidity:.3g} N m^2 (hair's bend springs, "
        f"kb = {params.bend:g} N/m, matched at {THETA_REF} rad)"
    )
    print(
        f"Reference: a {links}-link pendulum, RK4 in float64 at {Chain(links, rigidity).substeps()} steps a frame; "
        "tip differences, RMS/max mm:"
    )
    print(
        f"  {half} vs {2 * links} links {_pair(tip_error(coarse, fine), 2)}, {links} vs {2 * links} links "
        f"{_pair(tip_error(reference, fine), 2)}, {half} links at h vs h/2 {_pair(tip_error(coarse, halved), 5)}"
    )
    print(
        f"  EI's uncertainty ({half} links, from EI): "
        + ", ".join(f"{k} {_pair(tip_error(v, coarse))}" for k, v in sensitivity.items())
    )
    print(
        f"  the mapping: the springs' tip from {params.nodes - 1}-link chains of equal node masses: "
        + ", ".join(f"{f:g} EI {_pair(tip_error(spring_tips, chain))}" for f, chain in chains.items())
    )
    heads = ("model", "substeps", "largest stretch", "tip vs reference", "vs own chain", f"ms/frame, {count} strands")
    print(f"\n{heads[0]:28s} {heads[1]:>8s}  {heads[2]:>15s}  {heads[3]:>16s}  {heads[4]:>12s}  {heads[5]}")
    print(f"{'':28s} {'':8s}  {'':15s}  {'RMS/max mm':>16s}  {'RMS/max mm':>12s}")
    for label, (substeps, worst, against, own) in rows.items():
        ms = statistics.median(times[label])
        print(f"{label:28s} {substeps:8d}  {worst:15.2g}  {_pair(against):>16s}  {_pair(own):>12s}  {ms:8.2f}")
    print(
        f"\nftl's velocity correction s: tip vs reference RMS/max mm, and the leftmost tip x in mm (the backswing; "
        f"reference {reference[:, 0].min() * 1e3:.0f})"
    )
    print(f"{'nodes':>5s}  " + "  ".join(f"{'s = ' + format(c, 'g'):>18s}" for c in CORRECTIONS))
    for nodes in FTL_NODES:
        cells = [f"{_pair(corrections[nodes, c][0])} {corrections[nodes, c][1] * 1e3:5.0f}" for c in CORRECTIONS]
        print(f"{nodes:5d}  " + "  ".join(f"{c:>18s}" for c in cells))
    print("\nftl's substep h (max_step): tip vs reference RMS/max mm (substeps a frame)")
    print(f"{'nodes, s':>9s}  " + "  ".join(f"{'h = 1/' + format(1 / h, '.0f'):>17s}" for h in STEPS))
    for nodes in FINE_NODES:
        for correction in (s, 1.0):
            cells = [f"{_pair(steps[nodes, correction, h][1])} ({steps[nodes, correction, h][0]})" for h in STEPS]
            print(f"{f'{nodes}, {correction:g}':>9s}  " + "  ".join(f"{c:>17s}" for c in cells))
    print(
        f"\n{args.repeats} timed runs of {TIMED_FRAMES} frames each, interleaved, {ti.cfg.cpu_max_num_threads} "
        f"threads; {time.perf_counter() - began:.0f} s in all"
    )
    return 0
