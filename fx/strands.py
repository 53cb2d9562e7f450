"""Inextensible strands: dynamic follow-the-leader (Mueller, Kim and Chentanez 2012, "Fast
Simulation of Inextensible Hair and Fur"), as an integrator a Simulation runs (stepping).

The pool is laid out as contiguous strands of `nodes` particles, root first: slot s * nodes + j
is node j of strand s. Pinned nodes (inverse mass 0: the roots) are kinematic, x <- x + h v, so a
preset drives them by setting their velocity each frame, as with any integrator. Each substep of
h seconds, for every strand (in parallel) and along it (in order, from the root):

    predict:  p_j = x_j + h v_j + h^2 (a_j + f_bend_j / m_j)      a_j: the local forces (gravity,
              wind, drag, ...) at (x_j, v_j, t), m/s^2; f_bend: N (below)
    follow:   p_j <- p_{j-1} + L (p_j - p_{j-1}) / |p_j - p_{j-1}|,   d_j = p_j(after) - p_j(before)
    collide:  a node that lands inside the head sphere (centre c(t) = c0 + (t - t0) u at the end of
              the substep, radius R: |p_j - c| < R) moves to the nearest point that is both on the
              sphere and L from p_{j-1} (the circle where the two spheres meet): segments stay L long,
              nodes outside
    velocity: v_j = (p_j - x_j) / h - s d_{j+1} / h      (the paper's velocity correction, d_N = 0)
    store:    x_j = p_j

L (m) is the segment length, s (unitless, 0..1, ~0.9) the velocity correction: it cancels the
momentum the follow step gives a node by moving its follower, which damps the strand (s = 0: the
root-heavy, jittery plain FTL; s = 1: fully damped). Every segment is exactly L long after each
substep by construction (to float rounding: 1e-6 relative in float32). Pinned nodes (other than
the root too: two pinned nodes clamp a strand's direction) are not moved by the follow step.

Bending is the discrete linear rod energy toward a straight rest shape,

    E = EI / (2 L^3) sum_k |b_k|^2,   b_k = x_{k-1} - 2 x_k + x_{k+1}   (k = 1 .. nodes - 2)
    f_bend_j = -dE/dx_j - (EI tau / L^3) (bv_{j-1} - 2 bv_j + bv_{j+1})   [N]

(|b_k| = L theta_k for a hinge angle theta_k, so E = sum EI theta_k^2 / (2 L), the energy of a rod
of bending rigidity EI in N m^2 at any resolution; bv: b of the velocities, tau in s the
Kelvin-Voigt retardation time of the bend). A clamped cantilever of length l and weight per length
w = m g / L sags at its tip by w l^4 / (8 EI) (small deflections). The bend is explicit: it bounds
the substep like a force of omega^2 = 16 EI / (m L^3), gamma = tau omega^2 (symplectic Euler's
bound, which the prediction is); with no bend the substep is `max_step` (the follow step is
unconditionally stable).

Frame-rate independence: the method is position based and its result depends on h, not on the
frame rate; strand_simulation() takes ceil(dt / max_step) substeps, so 30 and 60 fps run the same
h = 1/240 s at the default max_step (8 and 4 substeps a frame) and differ only in how the preset's
kinematic drivers sample the head's motion.

Every substep of a frame runs in one launch: strands are independent, so each thread takes two
strands (s and s + ceil(S / 2)) through all of them, walking both side by side. A walk is a chain of
dependent steps (a square root and a division a node), and the other strand's work fills their
wait; each strand's arithmetic is what it would be alone, so the results are the same bits (on this
machine the pairing made a frame 1.2-1.4x faster; a plain kernel paired the same way gains 1.39x).
No float atomics: the state is the same bits at any thread count.

A substep is one walk from the root, in registers but for the pool's columns: at node j it
predicts p_j, follows, collides, then stores node j - 1 (its velocity needs d_j). The prediction
reads the stored (start of substep) state of nodes j - 2 .. j + 2, but nodes up to j - 2 are stored
by then: so the walk carries node j - 1's stored x, v and the curvatures b_{j-1}, b_j from the
nodes before (of the positions, and of the velocities when tau > 0), and computes b_{j+1} from
nodes j .. j + 2, which it reads (not stored yet). Each b_k is computed once a substep; no scratch
field, no second pass. The sphere test compares |p_j - c|^2 (m^2) with (1.001 R)^2 first and takes
the square root only under it: |r| < R implies |r|^2 < (1.001 R)^2, so it is the same test.
"""

import math

import numpy as np
import taichi as ti

from fx import stability, validate, vec3
from fx.errors import ParameterError
from fx.forces.base import max_inv_mass
from fx.integrators import Integrator
from fx.simulation import Simulation
from fx.state import harvest_deaths

_TINY = 1e-12  # m: below this a direction is undefined and the node keeps the old one
# the values' order in the kernel's `k` argument
_L, _EI, _TAU, _S, _R, _C0, _U, _T0 = 0, 1, 2, 3, 4, 5, 8, 11
_VALUES = 12


@ti.data_oriented
class FollowTheLeader(Integrator):
    """Dynamic follow-the-leader for strands of `nodes` particles (stepping; see the module docstring).

    nodes: particles per strand, >= 2 (the pool's capacity is a whole number of strands).
    segment: m, L > 0, the length of every segment.
    rigidity: N m^2, EI >= 0, the bending rigidity (0: a limp chain).
    bend_damping: s, tau >= 0, the bend's retardation time.
    velocity_correction: unitless s in [0, 1] (the paper's s_damping, ~0.9).
    max_step: s, the longest substep (strand_simulation() takes ceil(dt / max_step)).
    sphere: (radius m, center (3,) m) of a collider, or None; move_sphere() moves it each frame.
    Everything but the class is a value: any setting runs the same compiled kernel.
    """

    name = "follow_the_leader"
    steps_frames = True  # Simulation.step calls frame(): all substeps of a frame in one launch

    def __init__(
        self,
        nodes: int,
        segment: float,
        rigidity: float = 0.0,
        bend_damping: float = 0.0,
        velocity_correction: float = 0.9,
        max_step: float = 1.0 / 240.0,
        sphere=None,
    ):
        self.nodes = validate.integer("nodes", nodes, low=2)
        self.segment = validate.scalar("segment", segment, low=0.0, low_open=True)
        self.rigidity = validate.scalar("rigidity", rigidity, low=0.0)
        self.bend_damping = validate.scalar("bend_damping", bend_damping, low=0.0)
        self.velocity_correction = validate.scalar("velocity_correction", velocity_correction, low=0.0, high=1.0)
        self.max_step = validate.scalar("max_step", max_step, low=0.0, low_open=True)
        self.sphere = None
        if sphere is not None:
            radius, center = sphere
            self.sphere = validate.scalar("sphere radius", radius, low=0.0, low_open=True)
            self.move_sphere(center)
        self._particles = None

    def settings(self) -> dict:
        sphere = None if self.sphere is None else (self.sphere, self.center)
        return {
            "nodes": self.nodes,
            "segment": self.segment,
            "rigidity": self.rigidity,
            "bend_damping": self.bend_damping,
            "velocity_correction": self.velocity_correction,
            "max_step": self.max_step,
            "sphere": sphere,
        }

    def structure(self) -> tuple:
        return (type(self),)  # every number is a kernel argument

    def __repr__(self) -> str:
        return (
            f"FollowTheLeader(nodes={self.nodes}, segment={self.segment!r}, rigidity={self.rigidity!r}, "
            f"velocity_correction={self.velocity_correction!r}, sphere={self.sphere!r})"
        )

    def move_sphere(self, center, velocity=(0.0, 0.0, 0.0), start_time: float = 0.0) -> None:
        """The collider's centre c0 (m) at start_time t0 (s, the simulation's clock), moving at
        velocity u (m/s) from then on; call it each frame, like fx.MovingSphere.move."""
        self.center = validate.vector3("center", center)
        self.velocity = validate.vector3("velocity", velocity)
        self.start_time = validate.scalar("start_time", start_time)

    def values(self) -> tuple:
        """The kernel's numbers (see _VALUES): L, EI, tau, s, R (negative: no sphere), c0, u, t0."""
        radius = -1.0 if self.sphere is None else self.sphere
        center = self.center if self.sphere is not None else (0.0, 0.0, 0.0)
        velocity = self.velocity if self.sphere is not None else (0.0, 0.0, 0.0)
        start = self.start_time if self.sphere is not None else 0.0
        return (
            self.segment,
            self.rigidity,
            self.bend_damping,
            self.velocity_correction,
            radius,
            *center,
            *velocity,
            start,
        )

    # ------------------------------------------------------------------ what Simulation asks
    def check(self, sim) -> None:
        if sim.pair_forces or sim.advection is not None:
            extra = [repr(f) for f in sim.pair_forces] + ([repr(sim.advection)] if sim.advection is not None else [])
            raise ParameterError(
                f"FollowTheLeader keeps segment lengths itself and bends with its own rigidity; "
                f"it takes local forces only (gravity, wind, drag), not {', '.join(extra)}"
            )
        if sim.particles.capacity % self.nodes:
            raise ParameterError(
                f"a pool of {sim.particles.capacity} slots is not a whole number of strands of {self.nodes} nodes"
            )
        self._particles = sim.particles

    def bend_rates(self) -> tuple:
        """(omega rad/s, gamma 1/s) of the bend: omega^2 = 16 EI / (m L^3), gamma = tau omega^2."""
        inv_m = max_inv_mass(self._particles) if self._particles is not None else 0.0
        omega2 = 16.0 * self.rigidity * inv_m / self.segment**3
        return math.sqrt(omega2), self.bend_damping * omega2

    def stable_step(self, omega, gamma, first_order=False):
        bend_omega, bend_gamma = self.bend_rates()
        return stability.symplectic_euler_step(math.hypot(omega, bend_omega), gamma + bend_gamma)

    def amplification(self, z):
        return 1.0 + z

    def step(self, prog, sim, h, t, check):
        self.frame(prog, sim, h, t, 1)

    def frame(self, prog, sim, h: float, t: float, substeps: int) -> int:
        """`substeps` substeps of h s from time t s, in one launch (the last tests for NaN/Inf), which
        harvests the pool's deaths last; they are booked here. Returns the sentinel's count."""
        pool = sim.particles
        values = np.asarray(sim.integrator.values(), dtype=pool.numpy_real)
        nodes = sim.integrator.nodes
        self._frame(
            prog,
            pool.base,
            pool.capacity // nodes,
            nodes,
            pool.number,
            h,
            t,
            substeps,
            pool.serial,
            values,
            pool.harvest_buffer,
        )
        return pool.take_harvest()

    # ------------------------------------------------------------------ kernels
    @ti.func
    def follow(self, leader, q, fallback, length):
        """The point at `length` from `leader` toward q (toward `fallback` when q is on it)."""
        r = q - leader
        n = vec3.norm(r)
        if n < _TINY:
            r = fallback
            n = ti.max(vec3.norm(r), _TINY)
        return leader + (length / n) * r

    @ti.func
    def collide(self, leader, q, center, radius, near2, length):
        """q inside the sphere (radius < 0: none) moved to the nearest point at `length` from `leader`
        on its surface: on the circle where the sphere about the leader meets it, toward q. near2 (m^2,
        negative: no sphere) is over radius^2: |r| < radius implies |r|^2 < near2, so the square root is
        taken near the sphere only, and the test is |r| < radius exactly."""
        r = q - center
        r2 = vec3.norm_sqr(r)
        inside = False
        if r2 < near2:  # (`and` evaluates both sides in a kernel)
            inside = ti.sqrt(r2) < radius
        if inside:
            axis = leader - center
            gap = vec3.norm(axis)
            if gap > _TINY:
                e = axis / gap
                along = (gap * gap + radius * radius - length * length) / (2.0 * gap)
                rho2 = radius * radius - along * along
                if rho2 > 0.0:  # else the spheres do not meet (a leader deep inside): q stays
                    side = r - vec3.dot(r, e) * e
                    if vec3.norm(side) < _TINY:  # q straight below the leader: any side will do
                        side = vec3.cross(e, ti.Vector([1.0, 0.0, 0.0]))
                        if vec3.norm(side) < 0.5:
                            side = vec3.cross(e, ti.Vector([0.0, 1.0, 0.0]))
                    q = center + along * e + (ti.sqrt(rho2) / vec3.norm(side)) * side
        return q

    @ti.kernel
    def _frame(
        self,
        prog: ti.template(),
        base: ti.i32,
        strands: ti.i32,
        nodes: ti.i32,
        number: ti.i32,
        h: float,
        t0: float,
        substeps: ti.i32,
        serial: ti.template(),
        k: ti.types.ndarray(),
        harvest: ti.types.ndarray(),
    ):
        p = prog.arena
        pairs = (strands + 1) // 2
        ti.loop_config(serialize=serial)  # small pools: a thread pool costs more than it saves
        for pair in range(pairs):
            # A thread walks two strands side by side (strand `pair` and strand `pair + pairs`): each
            # node's follow step waits on the one before it (a square root, a division), and the other
            # strand's work fills that wait. Each strand's arithmetic is the same as walked alone.
            # The constants, once a pair: computed here they live in registers (above the loop they
            # would be the kernel's global temporaries, loaded from memory at every use).
            length, s = k[_L], k[_S]
            stiffness = k[_EI] / (length * length * length)  # EI / L^3, N/m
            damping = stiffness * k[_TAU]  # EI tau / L^3, kg/s
            bends, viscous = stiffness > 0.0, damping > 0.0
            radius = k[_R]
            near2 = -1.0  # no sphere: no node is near it
            if radius > 0.0:
                near2 = (1.001 * radius) * (1.001 * radius)
            c0 = ti.Vector([k[_C0], k[_C0 + 1], k[_C0 + 2]])
            u = ti.Vector([k[_U], k[_U + 1], k[_U + 2]])
            t_sphere = k[_T0]
            zero = ti.Vector([0.0, 0.0, 0.0])
            first_a = base + pair * nodes
            second = pair + pairs < strands  # an odd count leaves the last thread one strand
            first_b = first_a
            if second:
                first_b = base + (pair + pairs) * nodes
            for step in range(substeps):
                t = t0 + step * h
                check = step == substeps - 1
                center = c0 + (t + h - t_sphere) * u  # where the sphere is at the end of the substep
                # One walk from the root: node j is predicted, followed and collided, then node j - 1 is
                # stored (its d_j known). Node j - 1's stored state is carried in x_a, v_a and the
                # curvatures b_{j-1}, b_j of the positions (bx_a, bx_b) and of the velocities (bv_a, bv_b),
                # for the nodes behind are stored by then; nodes j .. j + 2 are read (not stored yet).
                xa, va, bxa, bxb, bva, bvb, la, pa = self.walk_start(p, first_a, nodes, h, bends, viscous, zero)
                xb, vb, bya, byb, bwa, bwb, lb, pb = self.walk_start(p, first_b, nodes, h, bends, viscous, zero)
                for j in range(1, nodes):  # follow from the root; store node j - 1 once d_j is known
                    xa, va, bxa, bxb, bva, bvb, la, pa = self.walk_node(
                        prog,
                        first_a + j,
                        nodes - j,
                        number,
                        xa,
                        va,
                        bxa,
                        bxb,
                        bva,
                        bvb,
                        la,
                        pa,
                        h,
                        t,
                        check,
                        length,
                        s,
                        stiffness,
                        damping,
                        bends,
                        viscous,
                        center,
                        radius,
                        near2,
                        zero,
                    )
                    if second:
                        xb, vb, bya, byb, bwa, bwb, lb, pb = self.walk_node(
                            prog,
                            first_b + j,
                            nodes - j,
                            number,
                            xb,
                            vb,
                            bya,
                            byb,
                            bwa,
                            bwb,
                            lb,
                            pb,
                            h,
                            t,
                            check,
                            length,
                            s,
                            stiffness,
                            damping,
                            bends,
                            viscous,
                            center,
                            radius,
                            near2,
                            zero,
                        )
                self.store(prog, first_a + nodes - 1, number, xa, va, pa, zero, s, h, t, check)  # d_N = 0
                if second:
                    self.store(prog, first_b + nodes - 1, number, xb, vb, pb, zero, s, h, t, check)
        harvest_deaths(p, base, strands * nodes, number, serial, harvest)  # one launch less a frame

    @ti.func
    def curvatures(self, p, i, x, v, left, bends, viscous, zero):
        """b of the positions and of the velocities at the node after slot i (x, v: slot i's stored
        state; `left` nodes from i to the tip): x_i - 2 x_{i+1} + x_{i+2}, 0 past the strand's
        second-last node, without bending, or (velocities) without bend damping."""
        bx, bv = zero, zero
        if bends and left > 2:
            bx = x - 2.0 * p.pos[i + 1] + p.pos[i + 2]
            if viscous:
                bv = v - 2.0 * p.vel[i + 1] + p.vel[i + 2]
        return bx, bv

    @ti.func
    def walk_start(self, p, first, nodes, h, bends, viscous, zero):
        """The walk's carried state at the root: (x_a, v_a: the root's stored state; bx_a, bx_b, bv_a,
        bv_b: b_0 = 0 and b_1 of positions and velocities; leader: where the root goes; placed: the same)."""
        x_a, v_a = p.pos[first], p.vel[first]
        bx_b, bv_b = self.curvatures(p, first, x_a, v_a, nodes, bends, viscous, zero)
        leader = x_a + h * v_a
        return x_a, v_a, zero, bx_b, zero, bv_b, leader, leader

    @ti.func
    def walk_node(
        self,
        prog,
        i,
        left,
        number,
        x_a,
        v_a,
        bx_a,
        bx_b,
        bv_a,
        bv_b,
        leader,
        placed,
        h,
        t,
        check,
        length,
        s,
        stiffness,
        damping,
        bends,
        viscous,
        center,
        radius,
        near2,
        zero,
    ):
        """One step of the walk at slot i (`left` nodes from i to the tip, i included): node i predicted,
        followed and collided, node i - 1 stored; the carried state (see walk_start) moved on a node."""
        p = prog.arena
        x_b, v_b = p.pos[i], p.vel[i]
        bx_c, bv_c = self.curvatures(p, i, x_b, v_b, left, bends, viscous, zero)  # b_{j+1}
        q = x_b + h * v_b
        d = zero
        inv_m = p.inv_mass[i]
        if inv_m > 0.0:
            a = prog.acceleration(i, x_b, v_b, t)
            if bends:
                f = -stiffness * (bx_a - 2.0 * bx_b + bx_c)
                if viscous:
                    f -= damping * (bv_a - 2.0 * bv_b + bv_c)
                a += inv_m * f
            q += (h * h) * a
            moved = self.collide(leader, self.follow(leader, q, x_b - x_a, length), center, radius, near2, length)
            d = moved - q
            q = moved
        self.store(prog, i - 1, number, x_a, v_a, placed, d, s, h, t, check)
        return x_b, v_b, bx_b, bx_c, bv_b, bv_c, q, q

    @ti.func
    def store(self, prog, i, number, x, v, placed, d, s, h, t, check):
        """Node i, from its stored state (x, v), goes to `placed` with v = (placed - x - s d) / h (pinned:
        v is kept); dead nodes are not stored."""
        p = prog.arena
        if p.alive[i]:
            v_new = v  # pinned: kinematic
            if p.inv_mass[i] > 0.0:
                v_new = (placed - x - s * d) / h
            prog.commit(i, number, x, v, placed, v_new, t, h, check)


def strand_simulation(particles, forces, solver: FollowTheLeader, dt: float):
    """A Simulation of strands under local `forces` with `solver`, dt s a step, at least
    ceil(dt / max_step) substeps (more where the bend's stability bound asks for them)."""
    least = max(1, math.ceil(dt / solver.max_step - 1e-9))
    return Simulation(particles, forces, solver, dt, substeps="auto", min_substeps=least)
