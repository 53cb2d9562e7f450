"""Suites that build many scenes run in their own process: the property tests over every preset's
parameters (properties_suite.py) and the bench report's core and preset choices (bench_suite.py).

Taichi compiles kernels per field and never frees fields or kernels before its runtime ends, so
one process that builds every preset hundreds of times grows without bound: in a single process
the whole suite crashed (SIGSEGV inside a kernel launch) once these two joined it. A process of
their own each keeps the rest of the suite's runtime small.
"""

import subprocess
import sys
from pathlib import Path

import pytest

TESTS = Path(__file__).parent


@pytest.mark.parametrize("suite", ["properties_suite.py", "bench_suite.py"])
def test_suite_passes_in_its_own_process(suite):
    result = subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(TESTS / suite)],
        capture_output=True,
        text=True,
        timeout=900,
        cwd=TESTS.parent,
    )
    tail = "\n".join(result.stdout.splitlines()[-30:])
    assert result.returncode == 0, tail
    assert " passed" in tail.splitlines()[-1] and "failed" not in tail.splitlines()[-1], tail
