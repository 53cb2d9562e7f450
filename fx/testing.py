"""Regression tests on snapshots, for fx's own suite and for yours (a pytest plugin).

Installing fx registers this module with pytest (entry point `pytest11`), so any test can ask for
the `fx_regression` fixture (it needs pytest-regressions, in the `test` extra):

    def test_my_effect_keeps_its_look(fx_regression):
        effect = effects.build("fireworks", {"burst.count": 60}, seed=1)
        for _ in range(50):
            effect.scene.advance()
        fx_regression.check(effect, atol=1e-4)

The first run writes the reference (tests/<test module>/<test name>.npz) and fails, as
pytest-regressions does; later runs compare with it. `pytest --force-regen` rewrites every
reference after an intended change: look at the diff of what changed before committing it.

What is compared: for every pool, the live particles ordered by id: their ids exactly, then the
chosen columns (pos, vel, age, life by default) within |a - b| <= atol + rtol |b|. The ids make
a particle that was born, died or was dropped differently fail loudly rather than shift every
row by one.
"""

import numpy as np
import pytest

DEFAULT_COLUMNS = ("pos", "vel", "age", "life")


def snapshot_arrays(snap, columns=DEFAULT_COLUMNS) -> dict:
    """{"pool.id": ids, "pool.column": values, ...} of the live particles of a Snapshot, ordered by id."""
    arrays = {}
    for name, pool in snap.pools.items():
        live = pool.live()
        arrays[f"{name}.id"] = live["id"]
        for column in columns:
            if column in live:
                arrays[f"{name}.{column}"] = np.asarray(live[column], dtype=np.float64)
    return arrays


class SnapshotRegression:
    """Checks a scene, a simulation or a Snapshot against its stored reference (see the module)."""

    def __init__(self, ndarrays_regression):
        self._check = ndarrays_regression.check

    def check(
        self, subject, atol: float = 0.0, rtol: float = 0.0, columns=DEFAULT_COLUMNS, basename=None, tolerances=None
    ) -> None:
        """subject: an fx.Effect, an fx.Scene, an fx.Simulation or an fx.Snapshot. atol (in the columns' units),
        rtol: the default tolerance of every float column; tolerances: {"pool.column": {"atol": ...}}
        to set one column's own; ids are always compared exactly."""
        subject = getattr(subject, "scene", subject)  # an Effect's state is its scene's
        snap = subject.snapshot() if hasattr(subject, "snapshot") else subject
        arrays = snapshot_arrays(snap, columns)
        exact = {key: {"atol": 0, "rtol": 0} for key in arrays if key.endswith(".id")}
        self._check(
            arrays,
            basename=basename,
            default_tolerance={"atol": atol, "rtol": rtol},
            tolerances={**exact, **(tolerances or {})},
        )


@pytest.fixture
def fx_regression(ndarrays_regression):
    """A SnapshotRegression bound to this test's reference file."""
    return SnapshotRegression(ndarrays_regression)
