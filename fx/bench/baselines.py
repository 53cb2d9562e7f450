"""What the engine is measured against: its free-particle step (N particles under gravity + wind +
linear drag, symplectic Euler, one substep of 1/60 s, ageing and retirement, the NaN/Inf test), the
same step as one hand-written Taichi kernel and in NumPy, the NumPy version of a point splat, and
copies of a large buffer, whose bandwidth bounds how fast a step that streams the particles can be.
"""

import numpy as np
import taichi as ti

import fx
from fx.simulation import is_finite

GRAVITY = (0.0, -9.81, 0.0)
WIND = (3.0, 0.0, 1.0)
WIND_RATE = 0.8  # 1/s
DRAG = 0.05  # kg/s
MASS = 0.1  # kg
H = 1.0 / 60.0


def initial_state(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """(positions, velocities) of the n particles every variant of the step starts from."""
    rng = np.random.default_rng(seed)
    return rng.uniform(-1, 1, (n, 3)), rng.normal(0, 5, (n, 3))


def engine_forces() -> list:
    return [fx.Gravity(GRAVITY), fx.Wind(WIND, coupling=WIND_RATE), fx.Drag(DRAG)]


def engine_simulation(n: int, integrator=None, substeps="auto") -> fx.Simulation:
    """The engine's simulation of the scene (symplectic Euler unless another integrator is given)."""
    pos, vel = initial_state(n)
    p = fx.Particles(capacity=n)
    p.add(pos=pos, vel=vel, mass=MASS)
    return fx.Simulation(
        p, forces=engine_forces(), integrator=integrator or fx.SymplecticEuler(), dt=H, substeps=substeps
    )


def engine_step(n: int):
    """The engine's step of the scene, as a function of no arguments."""
    return engine_simulation(n).step


@ti.data_oriented
class HandKernel:
    """The same step written as one flat kernel, by hand."""

    def __init__(self, n: int):
        real = fx.runtime.real()
        pos, vel = initial_state(n)
        self.x = ti.Vector.field(3, real, n)
        self.v = ti.Vector.field(3, real, n)
        self.inv_m = ti.field(real, n)
        self.age = ti.field(real, n)
        self.life = ti.field(real, n)
        self.alive = ti.field(ti.u8, n)
        self.flagged = ti.field(ti.i32, ())
        np_real = np.float64 if real == ti.f64 else np.float32
        self.x.from_numpy(pos.astype(np_real))
        self.v.from_numpy(vel.astype(np_real))
        self.inv_m.fill(1.0 / MASS)
        self.life.fill(float("inf"))
        self.alive.fill(1)

    @ti.kernel
    def step(self):
        """With the engine's NaN/Inf test: keep the old state and flag the particle if not finite."""
        g = ti.Vector(GRAVITY)
        w = ti.Vector(WIND)
        for i in self.x:
            if self.alive[i]:
                x, v = self.x[i], self.v[i]
                a = g + WIND_RATE * (w - v) + self.inv_m[i] * (-DRAG * v)
                v_new = v + H * a
                x_new = x + H * v_new
                bad = 0
                if is_finite(x_new.sum() + v_new.sum()):
                    self.x[i], self.v[i] = x_new, v_new
                else:
                    bad = (0 if is_finite(x_new.sum()) else 1) + (0 if is_finite(v_new.sum()) else 2)
                    if bad == 0:
                        self.x[i], self.v[i] = x_new, v_new
                self.age[i] += H
                if self.age[i] + 1e-3 * H >= self.life[i]:
                    self.alive[i] = ti.u8(0)
                elif bad != 0:
                    self.alive[i] |= ti.cast(bad << 1, ti.u8)
                    ti.atomic_add(self.flagged[None], 1)

    @ti.kernel
    def step_unchecked(self):
        """The bare arithmetic: no NaN/Inf test."""
        g = ti.Vector(GRAVITY)
        w = ti.Vector(WIND)
        for i in self.x:
            if self.alive[i]:
                v = self.v[i]
                a = g + WIND_RATE * (w - v) + self.inv_m[i] * (-DRAG * v)
                v += H * a
                self.v[i] = v
                self.x[i] += H * v
                self.age[i] += H
                if self.age[i] + 1e-3 * H >= self.life[i]:
                    self.alive[i] = ti.u8(0)


class NumpyStep:
    """The same step in NumPy (float32 like the default fields, updated in place)."""

    def __init__(self, n: int):
        pos, vel = initial_state(n)
        self.x, self.v = pos.astype(np.float32), vel.astype(np.float32)
        self.inv_m = np.full(n, 1.0 / MASS, np.float32)
        self.age = np.zeros(n, np.float32)
        self.life = np.full(n, np.inf, np.float32)
        self.alive = np.ones(n, bool)
        self.g, self.w = np.float32(GRAVITY), np.float32(WIND)

    def step(self):
        live = self.alive
        v = self.v[live]
        a = self.g + np.float32(WIND_RATE) * (self.w - v) - np.float32(DRAG) * self.inv_m[live, None] * v
        v += np.float32(H) * a
        self.v[live] = v
        self.x[live] += np.float32(H) * v
        self.age[live] += np.float32(H)
        self.alive &= self.age + np.float32(1e-3 * H) < self.life


class NumpySplat:
    """NumPy doing a point splat's work from a float32 positions array: the perspective projection,
    the in-frame test and the accumulation (np.bincount, one per tap, times the layer colour)."""

    def __init__(self, pos: np.ndarray, camera, size: int):
        self.pos, self.size = pos.astype(np.float32), size
        self.basis = np.stack([np.asarray(v, np.float32) for v in camera.basis()], axis=1)  # right, up, forward
        self.eye, self.focal = np.asarray(camera.eye, np.float32), np.float32(camera.focal(size))
        self.white = np.ones(3, np.float32)

    def project(self):
        """(x, y) in pixels and whether each point is in front of the camera."""
        d = (self.pos - self.eye) @ self.basis
        scale = self.focal / d[:, 2]
        half = np.float32(self.size / 2)
        return half + scale * d[:, 0], half + scale * d[:, 1], d[:, 2] > 0

    def nearest_index(self) -> np.ndarray:
        """The flat pixel index of every point that lands in the frame (nearest pixel)."""
        x, y, front = self.project()
        i, j = x.astype(np.int32), y.astype(np.int32)
        keep = front & (i >= 0) & (i < self.size) & (j >= 0) & (j < self.size)
        return (i * self.size + j)[keep]

    def accumulate(self, index: np.ndarray) -> np.ndarray:
        """One unit of light per point at its pixel, times the colour."""
        return np.bincount(index, minlength=self.size * self.size)[:, None] * self.white

    def nearest(self) -> np.ndarray:
        return self.accumulate(self.nearest_index())

    def bilinear(self) -> np.ndarray:
        size = self.size
        x, y, front = self.project()
        x, y = x - 0.5, y - 0.5
        i0, j0 = np.floor(x).astype(np.int32), np.floor(y).astype(np.int32)
        fx_, fy_ = x - i0, y - j0
        total = np.zeros(size * size)
        for di in (0, 1):
            for dj in (0, 1):
                i, j = i0 + di, j0 + dj
                w = (fx_ if di else 1 - fx_) * (fy_ if dj else 1 - fy_)
                keep = front & (i >= 0) & (i < size) & (j >= 0) & (j < size)
                total += np.bincount((i * size + j)[keep], w[keep], minlength=size * size)
        return total[:, None] * self.white


# The engine's step reads alive (u8), pos, vel, inv_mass, age, life and writes pos, vel, age (the
# per-frame sentinel reads one counter, not the particles). Every line it writes was read first, so
# there is no extra write-allocate traffic.
def particle_bytes(real_bytes: int = 4) -> int:
    """Bytes of each particle the step reads: alive, pos, vel, inv_mass, age, life (f32: 37)."""
    return 1 + 3 * real_bytes + 3 * real_bytes + 3 * real_bytes


def bytes_per_particle_step(real_bytes: int = 4) -> int:
    """Bytes each particle's step must move between memory and the cores (f32: 65)."""
    write = 3 * real_bytes + 3 * real_bytes + real_bytes
    return particle_bytes(real_bytes) + write


@ti.kernel
def _copy(dst: ti.template(), src: ti.template()):
    for i in src:
        dst[i] = src[i]


COPY_MEGABYTES = 256  # large enough to leave the cache on most machines


class CopyBandwidth:
    """Two copies of a `megabytes` buffer, for the bound: NumPy's (libc memcpy, one core, streaming
    stores) and a Taichi kernel on every core, moving 16-byte vectors (a copy of single floats is
    limited by the loop's per-element cost, not by memory). Each copy moves 2 x megabytes (read +
    write counted)."""

    def __init__(self, megabytes: int = COPY_MEGABYTES):
        n = megabytes * 2**20 // 16
        self.moved = 2 * 16 * n
        self.src, self.dst = ti.Vector.field(4, ti.f32, n), ti.Vector.field(4, ti.f32, n)
        self.src.fill(1.0)
        self.a = np.ones(4 * n, np.float32)
        self.b = np.empty_like(self.a)

    def variants(self) -> dict:
        """name -> (copy function, copies per run, needs ti.sync), for timing.interleaved."""
        return {
            "copy (taichi)": (lambda: _copy(self.dst, self.src), 3, True),
            "copy (numpy)": (lambda: np.copyto(self.b, self.a), 3, False),
        }
