"""The numerics suites again in float64, in a subprocess (one precision per Taichi runtime).

There the f64-only tests (convergence orders) run and the tight tolerances apply: every integrator
runs in f64, Exponential is exact to 1e-10, explicit Euler's energy growth matches its formula to
1e-9, the hanging chain's strain profile matches to 1e-4.
"""

import os
import subprocess
import sys
from pathlib import Path

import pytest
from helpers import PRECISION

TESTS = Path(__file__).parent


@pytest.mark.skipif(PRECISION == "f64", reason="already running in float64")
def test_numerics_suites_pass_in_float64():
    env = dict(os.environ, FX_TEST_PRECISION="f64")
    files = [str(TESTS / name) for name in ("test_hard_cases.py", "test_rigid.py", "test_forces.py")]
    result = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *files],
        capture_output=True,
        text=True,
        env=env,
        timeout=900,
        cwd=TESTS.parent,
    )
    tail = "\n".join(result.stdout.splitlines()[-40:])
    assert result.returncode == 0, tail
    assert " passed" in tail and "skipped" not in tail.splitlines()[-1], tail
