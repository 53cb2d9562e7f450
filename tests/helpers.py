"""Helpers the tests share (pools, forces, tolerances by precision); fixtures are in conftest.py.

The precision is float32 unless FX_TEST_PRECISION=f64 is set; tests/test_precision.py reruns the
numerics suites that way in a subprocess (a process can hold only one precision).
"""

import os
import warnings

import numpy as np

import fx

PRECISION = os.environ.get("FX_TEST_PRECISION", "f32")


def by_precision(f32, f64):
    """The value (a tolerance, usually) for the precision this test process runs in."""
    return f64 if PRECISION == "f64" else f32


def unstable_simulation(*args, **kwargs):
    """A Simulation that is allowed to exceed its stability bound, without the warning."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return fx.Simulation(*args, allow_unstable=True, **kwargs)


def pool(pos, vel=None, mass=1.0, pinned=False, capacity=None):
    """A pool holding the given particles (ids 0..n-1 in order)."""
    pos = np.asarray(pos, dtype=float)
    p = fx.Particles(capacity=capacity or len(pos))
    p.add(pos=pos, vel=np.zeros_like(pos) if vel is None else vel, mass=mass, pinned=pinned)
    return p


def net_forces(forces, pos, vel=None, mass=1.0):
    """(n, 3) N: the net force the engine computes on each particle of this state at t = 0."""
    return fx.Simulation(pool(pos, vel, mass), forces=forces).net_forces()
