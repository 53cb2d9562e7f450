"""compare(a, b): how two snapshots differ, particle by particle, matched by id (not by slot).

Per pool and per column: the largest absolute difference |a - b|, the largest relative one
|a - b| / |b|, how many particles differ beyond the tolerance and the first ids (smallest) that do;
plus the ids present in one snapshot and not the other. A value differs when

    |a - b| > atol + rtol * |b|        (numpy.isclose's rule, b the reference)

and NaN equals only NaN. With atol = rtol = 0 (the default) "equal" means bit for bit.
"""

import dataclasses
from pathlib import Path

import numpy as np

from fx import validate
from fx.snapshot import Snapshot, load

FIRST_IDS = 5  # how many differing ids a report names per column


@dataclasses.dataclass(frozen=True)
class ColumnDifference:
    """One column of one pool: max_abs, max_rel (inf where b = 0 and a is not), the number of
    particles beyond the tolerance and the first of their ids."""

    column: str
    max_abs: float
    max_rel: float
    count: int
    first_ids: tuple


@dataclasses.dataclass(frozen=True)
class PoolDifference:
    name: str
    compared: int  # particles present in both
    columns: tuple  # ColumnDifference per compared column
    only_in_a: tuple  # ids
    only_in_b: tuple

    @property
    def equal(self) -> bool:
        return not self.only_in_a and not self.only_in_b and all(c.count == 0 for c in self.columns)


@dataclasses.dataclass(frozen=True)
class Comparison:
    """The report compare() returns; str() is a short table. equal: within tolerance everywhere,
    the same particles and the same pools."""

    atol: float
    rtol: float
    pools: tuple  # PoolDifference per pool present in both
    pools_only_in_a: tuple
    pools_only_in_b: tuple
    notes: tuple  # recorded facts that differ (frame, parameters, ...): shown, not judged

    @property
    def equal(self) -> bool:
        return not self.pools_only_in_a and not self.pools_only_in_b and all(p.equal for p in self.pools)

    def __bool__(self) -> bool:
        return self.equal

    def assert_equal(self) -> None:
        """AssertionError with the table unless equal (for tests)."""
        if not self.equal:
            raise AssertionError("snapshots differ\n" + str(self))

    def __str__(self) -> str:
        """A short table: one row per column that differs at all; identical pools in one line."""
        rows = [("pool", "column", "max abs", "max rel", "beyond tol", "first ids")]
        same = []
        for pool in self.pools:
            changed = [c for c in pool.columns if c.max_abs > 0]
            if not changed and not pool.only_in_a and not pool.only_in_b:
                same.append(f"{pool.name} ({pool.compared})")
            for c in changed:
                rows.append(
                    (
                        pool.name,
                        c.column,
                        f"{c.max_abs:.3g}",
                        f"{c.max_rel:.3g}",
                        str(c.count),
                        ", ".join(map(str, c.first_ids)) or "-",
                    )
                )
            for label, ids in (("only in a", pool.only_in_a), ("only in b", pool.only_in_b)):
                if ids:
                    shown = ", ".join(map(str, ids[:FIRST_IDS])) + (" ..." if len(ids) > FIRST_IDS else "")
                    rows.append((pool.name, label, "", "", str(len(ids)), shown))
        lines = []
        if len(rows) > 1:
            widths = [max(len(row[k]) for row in rows) for k in range(6)]
            lines = ["  ".join(cell.ljust(widths[k]) for k, cell in enumerate(row)).rstrip() for row in rows]
        if same:
            lines.append("identical: " + ", ".join(same))
        lines += [f"pool {name!r} only in a" for name in self.pools_only_in_a]
        lines += [f"pool {name!r} only in b" for name in self.pools_only_in_b]
        lines += [f"note: {note}" for note in self.notes]
        verdict = "equal" if self.equal else "differ"
        tolerance = "bit for bit" if self.atol == 0 and self.rtol == 0 else f"atol {self.atol:g}, rtol {self.rtol:g}"
        particles = sum(p.compared for p in self.pools)
        lines.append(f"{verdict} ({tolerance}; {particles} particles matched by id in {len(self.pools)} pools)")
        return "\n".join(lines)


def compare(a, b, atol: float = 0.0, rtol: float = 0.0) -> Comparison:
    """Compare snapshots a and b (Snapshot objects or .npz paths); b is the reference."""
    a, b = _snapshot("a", a), _snapshot("b", b)
    atol = validate.scalar("atol", atol, low=0.0)
    rtol = validate.scalar("rtol", rtol, low=0.0)
    names = [name for name in a.pools if name in b.pools]
    pools = tuple(_compare_pool(name, a.pools[name].live(), b.pools[name].live(), atol, rtol) for name in names)
    return Comparison(
        atol=atol,
        rtol=rtol,
        pools=pools,
        pools_only_in_a=tuple(n for n in a.pools if n not in b.pools),
        pools_only_in_b=tuple(n for n in b.pools if n not in a.pools),
        notes=_meta_notes(a.meta, b.meta),
    )


def _snapshot(label, value) -> Snapshot:
    if isinstance(value, Snapshot):
        return value
    if isinstance(value, (str, Path)):
        return load(value)
    from fx.errors import ParameterError

    raise ParameterError(f"{label}={value!r} is not allowed; pass an fx Snapshot or the path of a saved one")


def _compare_pool(name, a: dict, b: dict, atol, rtol) -> PoolDifference:
    common, ia, ib = np.intersect1d(a["id"], b["id"], assume_unique=True, return_indices=True)
    columns = []
    for column in a:
        if column == "id" or column not in b:
            continue
        width = int(np.prod(a[column].shape[1:]))
        x = a[column][ia].astype(np.float64).reshape(len(common), width)
        y = b[column][ib].astype(np.float64).reshape(len(common), width)
        same = (x == y) | (np.isnan(x) & np.isnan(y))  # inf == inf too, though inf - inf is NaN
        with np.errstate(invalid="ignore", divide="ignore"):
            diff = np.where(same, 0.0, np.abs(x - y))
            diff = np.where(np.isnan(diff), np.inf, diff)  # NaN against a number: infinitely apart
            rel = np.where(diff == 0, 0.0, diff / np.abs(y))
        beyond = np.any(diff > atol + rtol * np.abs(np.nan_to_num(y)), axis=1)
        columns.append(
            ColumnDifference(
                column=column,
                max_abs=float(diff.max(initial=0.0)),
                max_rel=float(np.nan_to_num(rel, nan=np.inf).max(initial=0.0)),
                count=int(beyond.sum()),
                first_ids=tuple(int(i) for i in common[beyond][:FIRST_IDS]),
            )
        )
    return PoolDifference(
        name=name,
        compared=len(common),
        columns=tuple(columns),
        only_in_a=tuple(int(i) for i in np.setdiff1d(a["id"], b["id"])),
        only_in_b=tuple(int(i) for i in np.setdiff1d(b["id"], a["id"])),
    )


def _meta_notes(a: dict, b: dict) -> tuple:
    from fx.params import flatten

    notes = []
    for key in ("preset", "seed", "frame", "integrator", "substeps", "precision", "arch", "fx_version"):
        if a.get(key) != b.get(key):
            notes.append(f"{key}: {a.get(key)!r} in a, {b.get(key)!r} in b")
    pa, pb = flatten(a.get("parameters") or {}), flatten(b.get("parameters") or {})
    for key in sorted(set(pa) | set(pb)):
        if pa.get(key) != pb.get(key):
            notes.append(f"parameter {key}: {pa.get(key)!r} in a, {pb.get(key)!r} in b")
    return tuple(notes)
