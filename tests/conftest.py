"""Shared fixtures and helpers: one Taichi runtime per test process (cpu, f32, seed 0)."""

import numpy as np
import pytest

import fx


@pytest.fixture(scope="session", autouse=True)
def runtime():
    return fx.init(arch="cpu", precision="f32", seed=0)


def pool(pos, vel=None, mass=1.0, pinned=False, capacity=None):
    """A pool holding the given particles (ids 0..n-1 in order)."""
    pos = np.asarray(pos, dtype=float)
    p = fx.Particles(capacity=capacity or len(pos))
    p.add(pos=pos, vel=np.zeros_like(pos) if vel is None else vel, mass=mass, pinned=pinned)
    return p


def net_forces(forces, pos, vel=None, mass=1.0):
    """(n, 3) N: the net force the engine computes on each particle of this state at t = 0."""
    return fx.Simulation(pool(pos, vel, mass), forces=forces).forces()
