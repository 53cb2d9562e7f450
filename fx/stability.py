"""Stability bounds: the largest step an integrator can take on a scene without blowing up.

Every force reports Rates(omega, gamma): bounds on the natural frequency and damping rate it adds
(Gershgorin bounds for springs and contacts). The scene's rates add up, and the linear test
problem x'' = -omega^2 x - gamma x' has the eigenvalues

    lambda = (-gamma +- sqrt(gamma^2 - 4 omega^2)) / 2

An integrator is stable at step h when its amplification |R(h lambda)| <= 1 for both (for
Runge-Kutta methods R is the stability polynomial; Euler's is 1 + z). Symplectic Euler is not a
Runge-Kutta method on (x, v): its bound is the closed form h^2 omega^2 + 2 h gamma < 4.

For tracers advected by a flow field (x' = u(x)), the eigenvalues of grad u play the role of
lambda and every method is judged by its R (symplectic Euler then is plain Euler).
"""

import dataclasses
import math

import numpy as np

# |R| is computed in float64: allow its rounding, so RK4's |R(iy)| = 1 - y^6/72 + ... counts as
# stable at tiny y. A "stable" range narrower than _NEGLIGIBLE (in h |lambda|) is then a rounding
# artefact, not a usable step: explicit Euler and RK2 on an undamped oscillator have |R| > 1 for
# every h > 0 in exact arithmetic (|R|^2 = 1 + y^2 and 1 + y^4 / 4).
_ROUNDING = 1e-12
_NEGLIGIBLE = 1e-2

MARGIN = 0.9  # auto substeps use at most this fraction of the bound


def eigenvalues(omega: float, gamma: float) -> np.ndarray:
    """The two eigenvalues (complex, 1/s) of x'' = -omega^2 x - gamma x'."""
    root = np.sqrt(complex(gamma * gamma - 4.0 * omega * omega))
    return np.array([(-gamma + root) / 2.0, (-gamma - root) / 2.0])


def largest_stable_step(amplification, omega: float, gamma: float) -> float:
    """The largest h (s) with |R(h lambda)| <= 1 for every h' <= h; inf when no rate limits it,
    0 when no positive step is stable.

    amplification: R(z) for a complex array z. Scans h geometrically, then bisects the first
    stable-to-unstable crossing.
    """
    lam = eigenvalues(omega, gamma)
    scale = float(np.max(np.abs(lam)))
    if scale == 0.0:
        return math.inf

    def stable(h):
        return bool(np.all(np.abs(amplification(h * lam)) <= 1.0 + _ROUNDING))

    grid = np.geomspace(1e-9, 1e3, 1200) / scale
    ok = np.all(np.abs(amplification(np.outer(grid, lam))) <= 1.0 + _ROUNDING, axis=1)  # one vectorised scan
    if ok.all():
        return math.inf
    first_bad = int(np.argmin(ok))
    if first_bad == 0:
        return 0.0
    low, high = float(grid[first_bad - 1]), float(grid[first_bad])
    for _ in range(80):
        mid = 0.5 * (low + high)
        low, high = (mid, high) if stable(mid) else (low, mid)
    return 0.0 if low * scale < _NEGLIGIBLE else low


def largest_monotone_step(amplification, gamma: float) -> float:
    """The largest h (s) with R(-h gamma) >= 0: pure drag then decays without overshooting and
    flipping the velocity's sign every step (h gamma <= 1 for the Euler methods; RK2 and RK4 never
    overshoot). inf when gamma is 0."""
    if gamma == 0.0:
        return math.inf
    grid = np.geomspace(1e-6, 1e3, 1200) / gamma
    negative = grid[np.real(amplification(-gamma * grid + 0j)) < 0.0]
    if negative.size == 0:
        return math.inf
    low, high = 0.0, float(negative[0])
    for _ in range(80):
        mid = 0.5 * (low + high)
        low, high = (mid, high) if np.real(amplification(complex(-gamma * mid))) >= 0.0 else (low, mid)
    return low


def symplectic_euler_step(omega: float, gamma: float) -> float:
    """Symplectic Euler's bound, h^2 omega^2 + 2 h gamma < 4, solved for h (s)."""
    denominator = gamma + math.sqrt(gamma * gamma + 4.0 * omega * omega)
    if denominator < 4.0 / 1e300:  # no rate, or one so small (5e-324 1/s) that its square underflows
        return math.inf
    return 4.0 / denominator


@dataclasses.dataclass(frozen=True)
class StabilityReport:
    """What sim.stability() returns (a record; all times in s, rates in 1/s).

    bound: the largest stable substep for the scene's combined rates (inf: unlimited; 0: none).
    monotone: the largest substep at which drag decays without overshoot (auto substeps keep it).
    limiting_force: the force whose own bound is smallest (None when nothing limits the step).
    substeps: the substeps per dt in use; step: dt / substeps; auto: chosen automatically;
    stable: step <= bound.
    """

    integrator: str
    omega: float
    gamma: float
    bound: float
    monotone: float
    limiting_force: str | None
    dt: float
    substeps: int
    auto: bool

    @property
    def step(self) -> float:
        return self.dt / self.substeps

    @property
    def stable(self) -> bool:
        return self.step <= self.bound

    def __str__(self) -> str:
        bound = "unlimited" if math.isinf(self.bound) else f"{self.bound:.4g} s"
        limit = f" (set by {self.limiting_force})" if self.limiting_force else ""
        mode = "auto" if self.auto else "fixed"
        return (
            f"{self.integrator}: stable substep {bound}{limit}; omega {self.omega:.4g} rad/s, "
            f"gamma {self.gamma:.4g} 1/s; using {self.substeps} substeps ({mode}) of {self.step:.4g} s"
        )


def auto_substeps(dt: float, bound: float, monotone: float = math.inf) -> int:
    """Fewest substeps per dt that keep each within MARGIN of the stability bound and within the
    monotone step (no overshoot under drag)."""
    count = 1
    if not math.isinf(bound):
        count = max(count, math.ceil(dt / (MARGIN * bound) - 1e-9))
    if not math.isinf(monotone):
        count = max(count, math.ceil(dt / monotone - 1e-9))
    return count
