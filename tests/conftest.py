"""Shared fixtures: one Taichi runtime per test process (cpu, seed 0), in the precision the helpers
name (float32 unless FX_TEST_PRECISION=f64); the tests' shared helpers are in helpers.py.
"""

import pytest
from helpers import PRECISION

import fx


def pytest_configure(config):
    config.addinivalue_line("markers", "f64: needs float64 arithmetic; runs in the f64 subprocess only")


def pytest_collection_modifyitems(config, items):
    if PRECISION == "f64":
        return
    skip = pytest.mark.skip(reason="needs float64: run by tests/test_precision.py in an f64 subprocess")
    for item in items:
        if "f64" in item.keywords:
            item.add_marker(skip)


@pytest.fixture(scope="session", autouse=True)
def runtime():
    return fx.init(arch="cpu", precision=PRECISION, seed=0)
