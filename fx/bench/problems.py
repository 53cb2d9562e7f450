"""The reference problems of the report's accuracy half: each has parameters, a reference
solution (analytic where one exists, else float64 RK4 at a tiny step with its own convergence
shown) and an error measure in scene units, sampled at frame times. A problem builds one
Simulation of `copies` identical systems (so wall time measures particle work, not only kernel
launches) and observes copy 0; run() steps it at any substep count on the same compiled kernels
(h = dt / S is a kernel argument, so changing S and restoring the start recompiles nothing).
"""

import math
import warnings

import numpy as np

import fx
from fx.bench import timing
from fx.errors import NumericalError

FPS = 30.0
G = 9.81


def work_per_substep(integrator) -> int:
    """Force evaluations per substep: stages, plus XPBD's constraint sweeps (each visits every
    spring once, as a force evaluation does)."""
    return integrator.evaluations + getattr(integrator, "iterations", 0)


def _ladder(low: int, high: int) -> tuple:
    """Powers of two from low to high."""
    out, s = [], low
    while s <= high:
        out.append(s)
        s *= 2
    return tuple(out)


def _ladders(integrator: str, quick: bool) -> tuple:
    """Substep counts for the smooth problems: down to where each method's error reaches the
    float64 floor (RK4 gets there by 16), three points in quick mode."""
    if quick:
        return {"rk4": (1, 2, 4), "midpoint": (2, 4, 8), "exponential": (1, 2)}.get(integrator, (4, 8, 16))
    return {"rk4": _ladder(1, 16), "midpoint": _ladder(1, 32), "exponential": (1, 2, 4), "euler": _ladder(2, 64)}.get(
        integrator, _ladder(1, 64)
    )


class Problem:
    """Base of the reference problems (parameters only; build() makes the state)."""

    name = title = parameters = reference = measure = ""
    frames = 60
    scale = 1.0  # m: the size errors are judged against (the floor of measurable orders is relative to it)
    orders = {}  # integrator name -> theoretical order (math.inf: exact)

    def substeps(self, integrator: str, quick: bool) -> tuple:
        raise NotImplementedError

    def build(self, integrator, copies: int):
        """(simulation, observe): observe() -> (positions, velocities) of copy 0, float64."""
        raise NotImplementedError

    def exact(self) -> np.ndarray:
        """(frames, k, 3) reference positions of copy 0's tracked particles at frame times 1..frames."""
        raise NotImplementedError

    def extras(self, pos: np.ndarray, vel: np.ndarray) -> dict:
        """Further error measures from copy 0's (frames, k, 3) track."""
        return {}

    def reference_check(self) -> float | None:
        """For numerical references: max difference between the reference and one at twice its step."""
        return None


def _pool(pos, vel, mass, pinned=False, copies=1):
    pos, vel = np.asarray(pos, float), np.asarray(vel, float)
    k = len(pos)
    p = fx.Particles(capacity=k * copies)
    p.add(
        pos=np.tile(pos, (copies, 1)),
        vel=np.tile(vel, (copies, 1)),
        mass=np.tile(np.broadcast_to(mass, k), copies),
        pinned=np.tile(np.broadcast_to(pinned, k), copies),
    )
    return p


def _observer(p, k):
    def observe():
        return p.array("pos")[:k].astype(np.float64), p.array("vel")[:k].astype(np.float64)

    return observe


def _simulation(p, forces, integrator):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return fx.Simulation(p, forces=forces, integrator=integrator, dt=1.0 / FPS, substeps=1, allow_unstable=True)


class Spark(Problem):
    """A firework spark: a = g + k_w (w - v) - (c/m) v = (g + k_w w) - v / tau."""

    name, title = "spark", "firework spark under gravity, wind and drag"
    tau, wind_rate, wind = 0.1, 0.5, np.array([2.0, 0.0, 0.0])
    v0 = np.array([10.0, 30.0, 0.0])
    frames, scale = 30, 10.0
    parameters = "v0 = (10, 30, 0) m/s, wind (2, 0, 0) m/s at k_w = 0.5/s, drag c/m = 9.5/s (tau = 0.1 s), 1 s"
    reference = "closed form: v_T = (g + k_w w) tau, x = v_T t + (v0 - v_T) tau (1 - e^(-t/tau))"
    measure = "max position error over frames (m)"
    orders = {"euler": 1, "symplectic_euler": 1, "midpoint": 2, "rk4": 4, "exponential": math.inf}

    def substeps(self, integrator, quick):
        return _ladders(integrator, quick)

    def build(self, integrator, copies):
        mass = 1.0 / (1.0 / self.tau - self.wind_rate)
        p = _pool([[0.0, 0.0, 0.0]], [self.v0], mass, copies=copies)
        forces = [fx.Gravity((0, -G, 0)), fx.Wind(tuple(self.wind), coupling=self.wind_rate), fx.Drag(1.0)]
        return _simulation(p, forces, integrator), _observer(p, 1)

    def exact(self):
        t = np.arange(1, self.frames + 1)[:, None] / FPS
        terminal = (np.array([0, -G, 0]) + self.wind_rate * self.wind) * self.tau
        pos = terminal * t + (self.v0 - terminal) * self.tau * (1 - np.exp(-t / self.tau))
        return pos[:, None, :]


class Spring(Problem):
    """A damped 1 Hz spring: a bob on a spring of rest length 0.5 m to a pinned anchor, moving along
    the spring, so x'' = -w^2 x - 2 zeta w x' exactly."""

    name, title = "spring", "damped spring"
    omega, zeta, x0, rest = 2 * math.pi, 0.04, 0.1, 0.5
    frames, scale = 30, 0.1
    parameters = "m = 1 kg, k = 4 pi^2 N/m (1 Hz), zeta = 0.04, x0 = 0.1 m from rest, 1 s"
    reference = "closed form: x = x0 e^(-zeta w t) (cos w_d t + zeta w / w_d sin w_d t)"
    measure = "max position error over frames (m); energy error (max |E - E_exact| / E0)"
    orders = {"euler": 1, "symplectic_euler": 1, "midpoint": 2, "rk4": 4, "xpbd": 1}

    def substeps(self, integrator, quick):
        return _ladders(integrator, quick)

    def build(self, integrator, copies):
        p = _pool(
            [[0.0, 0.0, 0.0], [self.rest + self.x0, 0.0, 0.0]],
            [[0, 0, 0]] * 2,
            1.0,
            pinned=[True, False],
            copies=copies,
        )
        pairs = [(2 * c, 2 * c + 1) for c in range(copies)]
        springs = fx.Springs(pairs, rest=self.rest, ks=self.omega**2, kd=2 * self.zeta * self.omega)
        return _simulation(p, [springs], integrator), _observer(p, 2)

    def _closed(self, t):
        w, z = self.omega, self.zeta
        wd = w * math.sqrt(1 - z * z)
        decay = np.exp(-z * w * t)
        x = self.x0 * decay * (np.cos(wd * t) + z * w / wd * np.sin(wd * t))
        v = -self.x0 * decay * (w * w / wd) * np.sin(wd * t)
        return x, v

    def exact(self):
        t = np.arange(1, self.frames + 1) / FPS
        x, _ = self._closed(t)
        pos = np.zeros((self.frames, 2, 3))
        pos[:, 1, 0] = self.rest + x
        return pos

    def extras(self, pos, vel):
        t = np.arange(1, self.frames + 1) / FPS
        x, v = self._closed(t)
        e_exact = 0.5 * v**2 + 0.5 * self.omega**2 * x**2
        e = 0.5 * np.sum(vel[:, 1] ** 2, axis=1) + 0.5 * self.omega**2 * (pos[:, 1, 0] - self.rest) ** 2
        return {"energy_error": float(np.max(np.abs(e - e_exact)) / (0.5 * self.omega**2 * self.x0**2))}


class VortexTracer(Problem):
    """A massless tracer in a rigid vortex about +y: x' = W y x x, a circle of radius 1."""

    name, title = "vortex", "vortex tracer"
    w = 2 * math.pi
    frames, scale = 30, 1.0
    parameters = "u = W y x x, W = 2 pi rad/s, start (1, 0, 0), one turn in 1 s"
    reference = "the circle x = (cos W t, 0, -sin W t)"
    measure = "max position error over frames (m); radius error"
    orders = {"euler": 1, "symplectic_euler": 1, "midpoint": 2, "rk4": 4}

    def substeps(self, integrator, quick):
        return _ladders(integrator, quick)

    def build(self, integrator, copies):
        p = _pool([[1.0, 0.0, 0.0]], [[0, 0, 0]], 1.0, copies=copies)
        return _simulation(p, [fx.Advect(fx.Vortex(angular_velocity=self.w))], integrator), _observer(p, 1)

    def exact(self):
        t = np.arange(1, self.frames + 1) / FPS
        return np.stack([np.cos(self.w * t), np.zeros_like(t), -np.sin(self.w * t)], axis=1)[:, None, :]

    def extras(self, pos, vel):
        return {"radius_error": float(np.max(np.abs(np.linalg.norm(pos[:, 0], axis=1) - 1.0)))}


class Strand(Problem):
    """A 10-link chain pinned at its root, released from the horizontal: it falls, swings
    through the vertical and whips its tip (test_t7_hair_whip in tests/test_hard_cases.py, shortened)."""

    name, title = "strand", "strand released from the horizontal (hanging, then whipping)"
    links, length, mass, k = 10, 0.5, 1e-3, 98.1
    frames, scale = 15, 0.5
    parameters = "10 links, L = 0.5 m, M = 1 g, k = 98.1 N/m per link (w_max ~ 1980 rad/s), root pinned, 0.5 s"
    reference = "numpy float64 RK4 at h_ref = h_min / 16; its own error: the difference to h = 2 h_ref"
    measure = "max node position error over frames (m); max strain; energy gain / (M g L / 2)"
    orders = {"symplectic_euler": 1, "rk4": 4, "xpbd": 1}
    _cache = {}

    def __init__(self, quick: bool = False):
        self.quick = quick

    def substeps(self, integrator, quick):
        if quick:
            return {"symplectic_euler": (64, 128), "rk4": (32, 64), "xpbd": (16, 32)}[integrator]
        return {"symplectic_euler": _ladder(64, 512), "rk4": _ladder(32, 128), "xpbd": _ladder(8, 512)}[integrator]

    @property
    def rest(self):
        return self.length / self.links

    def build(self, integrator, copies):
        n = self.links + 1
        pos = np.zeros((n, 3))
        pos[:, 0] = np.arange(n) * self.rest
        p = _pool(pos, np.zeros((n, 3)), self.mass / self.links, pinned=np.arange(n) == 0, copies=copies)
        pairs = [(c * n + j, c * n + j + 1) for c in range(copies) for j in range(self.links)]
        springs = fx.Springs(pairs, rest=self.rest, ks=self.k)
        return _simulation(p, [springs, fx.Gravity((0, -G, 0))], integrator), _observer(p, n)

    def _rk4_reference(self, substeps):
        """numpy float64 RK4 of the same chain, positions at frame times."""
        n, m, r, k = self.links + 1, self.mass / self.links, self.rest, self.k
        x = np.zeros((n, 3))
        x[:, 0] = np.arange(n) * r
        v = np.zeros((n, 3))
        g = np.array([0.0, -G, 0.0])

        def accel(x):
            dx = x[:-1] - x[1:]
            length = np.sqrt(np.einsum("ij,ij->i", dx, dx))
            f = (-k * (length - r) / length)[:, None] * dx
            a = np.empty_like(x)
            a[:-1] = f
            a[-1] = 0.0
            a[1:] -= f
            a = a / m + g
            a[0] = 0.0
            return a

        h = 1.0 / FPS / substeps
        out = []
        for _ in range(self.frames):
            for _ in range(substeps):
                a1 = accel(x)
                a2 = accel(x + 0.5 * h * v)
                v2 = v + 0.5 * h * a1
                a3 = accel(x + 0.5 * h * v2)
                v3 = v + 0.5 * h * a2
                a4 = accel(x + h * v3)
                v4 = v + h * a3
                x = x + h / 6 * (v + 2 * v2 + 2 * v3 + v4)
                v = v + h / 6 * (a1 + 2 * a2 + 2 * a3 + a4)
            out.append(x.copy())
        return np.array(out)

    def _references(self):
        key = self.quick
        if key not in self._cache:
            finest = max(max(self.substeps(i, self.quick)) for i in self.orders)
            fine = self._rk4_reference(16 * finest)
            coarse = self._rk4_reference(8 * finest)
            self._cache[key] = (fine, float(np.max(np.linalg.norm(fine - coarse, axis=2))), 16 * finest)
        return self._cache[key]

    def exact(self):
        return self._references()[0]

    def reference_check(self):
        return self._references()[1]

    def reference_substeps(self):
        return self._references()[2]

    def extras(self, pos, vel):
        m, r = self.mass / self.links, self.rest
        seg = np.linalg.norm(np.diff(pos, axis=1), axis=2)
        stretch = seg - r
        energy = (
            0.5 * m * np.sum(vel[:, 1:] ** 2, axis=(1, 2))
            + m * G * np.sum(pos[:, 1:, 1], axis=1)
            + 0.5 * self.k * np.sum(stretch**2, axis=1)
        )
        return {
            "max_strain": float(np.max(np.abs(seg / r - 1))),
            "energy_gain": float(np.max(energy) / (self.mass * G * self.length / 2)),
        }  # E0 = 0


class Contact(Problem):
    """A ball dropped on a damped penalty floor: f = (-k y - c y') while y < 0, plus gravity."""

    name, title = "contact", "ground contact (damped penalty floor)"
    m, k, zeta, y0 = 0.01, 100.0, 0.1, 0.5
    frames, scale = 45, 0.5
    parameters = (
        "m = 10 g dropped from 0.5 m, floor k = 100 N/m (contact time pi sqrt(m/k) = 31 ms), "
        "zeta = 0.1 (e = 0.729), 1.5 s (4 bounces)"
    )
    reference = "piecewise closed form: free fall, damped oscillation while y < 0 (exit by bisection), free fall"
    measure = "max position error over frames (m)"
    orders = {"euler": 1, "symplectic_euler": 1, "midpoint": 1, "rk4": 1}  # the dashpot switches on: O(h)

    @property
    def damping(self):
        return 2 * self.zeta * math.sqrt(self.k * self.m)

    def substeps(self, integrator, quick):
        if quick:
            return {"euler": (32, 64), "symplectic_euler": (4, 8), "midpoint": (4, 8), "rk4": (2, 4)}[integrator]
        low = {"euler": 32, "symplectic_euler": 2, "midpoint": 4, "rk4": 2}[integrator]
        return _ladder(low, 128 if integrator == "rk4" else 256)

    def build(self, integrator, copies):
        p = _pool([[0.0, self.y0, 0.0]], [[0, 0, 0]], self.m, copies=copies)
        floor = fx.PlaneWall(point=(0, 0, 0), normal=(0, 1, 0), stiffness=self.k, damping=self.damping)
        return _simulation(p, [fx.Gravity((0, -G, 0)), floor], integrator), _observer(p, 1)

    def trajectory(self, times):
        """(y, v, first-bounce restitution) at the given increasing times, phase by phase."""
        w = math.sqrt(self.k / self.m)
        z = self.zeta
        wd = w * math.sqrt(1 - z * z)
        y_eq = -self.m * G / self.k
        out_y, out_v = np.empty(len(times)), np.empty(len(times))
        t0, y, v = 0.0, self.y0, 0.0
        idx, restitution = 0, None
        while idx < len(times):
            # free flight from (t0, y >= 0, v) until y = 0 going down
            t_hit = t0 + (v + math.sqrt(v * v + 2 * G * y)) / G
            while idx < len(times) and times[idx] <= t_hit:
                s = times[idx] - t0
                out_y[idx], out_v[idx] = y + v * s - 0.5 * G * s * s, v - G * s
                idx += 1
            v_in = v - G * (t_hit - t0)
            # contact: u = y - y_eq = e^(-z w s) (A cos wd s + B sin wd s), u(0) = -y_eq, u'(0) = v_in
            a_ = -y_eq
            b_ = (v_in + z * w * a_) / wd

            def motion(s, a_=a_, b_=b_):  # this bounce's constants, bound now
                e = math.exp(-z * w * s)
                c, sn = math.cos(wd * s), math.sin(wd * s)
                u = e * (a_ * c + b_ * sn)
                du = e * ((-z * w * a_ + wd * b_) * c + (-z * w * b_ - wd * a_) * sn)
                return y_eq + u, du

            # exit: the first s > 0 with y(s) = 0 (y < 0 just after entry): bracket, then bisect
            step = math.pi / wd / 50
            s_low, s = 1e-12, step
            while motion(s)[0] < 0.0:
                s_low, s = s, s + step
            s_high = s
            for _ in range(200):
                mid = 0.5 * (s_low + s_high)
                s_low, s_high = (mid, s_high) if motion(mid)[0] < 0.0 else (s_low, mid)
            t_exit = t_hit + s_high
            while idx < len(times) and times[idx] <= t_exit:
                out_y[idx], out_v[idx] = motion(times[idx] - t_hit)
                idx += 1
            t0, y, v = t_exit, 0.0, motion(s_high)[1]
            restitution = v / -v_in if restitution is None else restitution
        return out_y, out_v, restitution

    def exact(self):
        t = np.arange(1, self.frames + 1) / FPS
        y, _, _ = self.trajectory(t)
        pos = np.zeros((self.frames, 1, 3))
        pos[:, 0, 1] = y
        return pos


def problems(quick: bool = False) -> list:
    return [Spark(), Spring(), VortexTracer(), Strand(quick), Contact()]


def run(sim, observe, snap, substeps: int, frames: int):
    """Copy 0's (positions, velocities) at each frame, or None if the run went non-finite."""
    pos, vel = [], []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        sim.configure(substeps=substeps, allow_unstable=True)
        sim.restore(snap)
        try:
            for _ in range(frames):
                sim.step()
                x, v = observe()
                pos.append(x)
                vel.append(v)
        except NumericalError:
            return None
    pos, vel = np.array(pos), np.array(vel)
    if not (np.all(np.isfinite(pos)) and np.all(np.isfinite(vel))):
        return None
    return pos, vel


def time_run(sim, snap, substeps: int, frames: int, repeats: int) -> list:
    """Seconds per frame (S substeps and the frame's NaN check), one value per repeat of `frames`
    frames from the start; compilation excluded (the accuracy run before compiled every kernel),
    ti.sync() before each clock read. The cost of a frame does not change along a run."""
    times = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        sim.configure(substeps=substeps, allow_unstable=True)
        for _ in range(repeats):
            sim.restore(snap)
            times.append(timing.clock(sim.step, frames))
    return times


def local_orders(substeps, errors) -> list:
    """log2(e(S) / e(2S)) between successive halvings of the step (NaN where either is unusable)."""
    out = []
    for (s0, e0), (s1, e1) in zip(zip(substeps, errors), zip(substeps[1:], errors[1:])):
        if e0 > 0 and e1 > 0 and math.isfinite(e0) and math.isfinite(e1):
            out.append(math.log(e0 / e1) / math.log(s1 / s0))
        else:
            out.append(math.nan)
    return out


def measured_order(substeps, errors, floor: float) -> float:
    """The order in the asymptotic range: the local order of the finest halving whose finer error
    is still above `floor` (rounding) and whose coarser run was stable; NaN if none qualifies."""
    orders = local_orders(substeps, errors)
    best = math.nan
    for k, order in enumerate(orders):
        if errors[k + 1] > floor and math.isfinite(order):
            best = order
    return best
