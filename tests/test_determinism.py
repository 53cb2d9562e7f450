"""The same scene gives a bit-identical state on every run and every thread count."""

import subprocess
import sys
from pathlib import Path

SCRIPT = Path(__file__).with_name("determinism_run.py")


def digest(threads: int) -> str:
    result = subprocess.run([sys.executable, str(SCRIPT), str(threads)], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    return result.stdout.strip()


def test_state_is_bit_identical_across_runs_and_thread_counts():
    one, two, two_again = digest(1), digest(2), digest(2)
    assert len(one) == 64
    assert one == two == two_again
