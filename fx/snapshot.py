"""Snapshots: the complete state of a simulation (or of a whole scene) at one moment.

A Snapshot is a record (state, frozen once taken):

    pools:       name -> PoolState: every column over every slot (free slots included, so a restore
                 reproduces the slot layout and with it the exact float sums), the next id, capacity
                 and optional column names;
    simulations: per simulation, the steps done, the substeps in use and the stability memo (the
                 force rates those substeps were chosen for), so a resumed run re-checks stability
                 exactly when the uninterrupted one would;
    counters:    name -> number, the host-side state of a scene (its frame, each emitter's spawned,
                 dropped and carried fraction);
    meta:        what made it (fx version, preset, parameters, seed, frame, time, dt, substeps,
                 integrator, precision, arch), for people and for diff, not for restoring.

take()/restore() copy to and from live simulations; save()/load() write and read a .npz file
(arrays as they are, everything else as one JSON entry, no pickle); compare() lives in
fx/compare.py.
"""

import dataclasses
import json
from pathlib import Path

import numpy as np

from fx.arena import ALIVE
from fx.errors import OutputError, ParameterError
from fx.files import atomic, check_folder, check_not_folder
from fx.forces.base import Rates
from fx.runtime import ensure_init
from fx.version import __version__

FORMAT = 1  # bumped when the file layout changes; load() refuses newer files
_META_KEY = "fx_snapshot"


@dataclasses.dataclass(frozen=True)
class PoolState:
    """One pool: columns (name -> (capacity, ...) array), next_id, capacity, optional column names."""

    columns: dict
    next_id: int
    capacity: int
    optional: tuple

    def live(self) -> dict:
        """The live particles' rows ordered by id: "id" and every column but alive."""
        alive = self.columns["alive"] & ALIVE == ALIVE
        order = np.argsort(self.columns["id"][alive], kind="stable")
        return {name: values[alive][order] for name, values in self.columns.items() if name != "alive"}


@dataclasses.dataclass(frozen=True)
class SimulationState:
    """One simulation's stepping state (Simulation.stepping_state()): steps done, substeps, the
    stability memo (rates: the (total, per force) Rates the substeps were chosen for, or None), and
    whether particles changed since its last stability check (then the next step re-checks)."""

    steps_done: int
    substeps: int
    rates: tuple
    pending: bool


@dataclasses.dataclass(frozen=True)
class Snapshot:
    """See the module docstring."""

    pools: dict
    simulations: tuple
    counters: dict
    meta: dict

    @property
    def frame(self):
        return self.meta.get("frame")

    def __repr__(self) -> str:
        alive = {name: int(np.count_nonzero(p.columns["alive"] & ALIVE)) for name, p in self.pools.items()}
        pools = ", ".join(f"{name}: {alive[name]}/{p.capacity}" for name, p in self.pools.items())
        return f"Snapshot(preset={self.meta.get('preset')!r}, frame={self.frame}, pools={{{pools}}})"


# ---------------------------------------------------------------------- take and restore
def pool_state(pool) -> PoolState:
    columns = pool.core_arrays()
    columns.update({name: pool.array(name) for name in pool.columns})
    return PoolState(columns=columns, next_id=pool.next_id, capacity=pool.capacity, optional=tuple(pool.columns))


def take(simulations, pools, counters=None, meta=None) -> Snapshot:
    """A snapshot of `simulations` (a list) and the named `pools` ({name: Particles})."""
    runtime = ensure_init()
    sims = tuple(sim.stepping_state() for sim in simulations)
    info = {"fx_version": __version__, "precision": runtime.precision, "arch": runtime.backend}
    if simulations:
        info.update(
            dt=simulations[0].dt,
            time=simulations[0].time,
            frame=simulations[0].steps_done,
            substeps=[s.substeps for s in simulations],
            integrator=[s.integrator.name for s in simulations],
        )
    info.update(meta or {})
    return Snapshot(
        pools={name: pool_state(pool) for name, pool in pools.items()},
        simulations=sims,
        counters=dict(counters or {}),
        meta=info,
    )


def check_fits(snap: Snapshot, simulations, pools, meta=None) -> None:
    """ParameterError saying what differs when `snap` cannot be restored into these pools
    (meta: the receiving scene's preset and parameters, to name the parameters that differ)."""
    meta = meta or {}
    problems = []
    theirs, preset = snap.meta.get("preset"), meta.get("preset")
    if preset is not None and theirs is not None and theirs != preset:
        problems.append(f"it is of preset {theirs!r}, this scene is {preset!r}")
    if sorted(snap.pools) != sorted(pools):
        problems.append(f"it has pools {sorted(snap.pools)}, this one has {sorted(pools)}")
    for name in sorted(set(snap.pools) & set(pools)):
        state, pool = snap.pools[name], pools[name]
        if state.capacity != pool.capacity:
            problems.append(f"pool {name!r} has capacity {state.capacity} there, {pool.capacity} here")
        if tuple(state.optional) != tuple(pool.columns):
            problems.append(f"pool {name!r} has columns {list(state.optional)} there, {list(pool.columns)} here")
    if len(snap.simulations) != len(simulations):
        problems.append(f"it has {len(snap.simulations)} simulations, this one has {len(simulations)}")
    dt = snap.meta.get("dt")
    if simulations and dt is not None and abs(dt - simulations[0].dt) > 1e-12 * dt:
        problems.append(
            f"it steps dt={dt:.6g} s (fps {1 / dt:.4g}), this one dt={simulations[0].dt:.6g} s "
            f"(fps {1 / simulations[0].dt:.4g})"
        )
    if problems:
        hint = _parameter_hint(snap.meta.get("parameters"), meta.get("parameters"))
        raise ParameterError("the snapshot does not fit: " + "; ".join(problems) + hint)


def restore(snap: Snapshot, simulations, pools, meta=None) -> None:
    """Write `snap` back into the pools and simulations (check_fits first); continuing is bit-identical."""
    check_fits(snap, simulations, pools, meta)
    write_back(snap, simulations, pools)


def write_back(snap: Snapshot, simulations, pools, checked: bool = False) -> None:
    """restore() without the fit check, for a caller that has made it (checked: see Scene.restore)."""
    for name, pool in pools.items():
        state = snap.pools[name]
        pool.load(state.columns, state.next_id, checked)
    for sim, state in zip(simulations, snap.simulations):
        sim.load_stepping_state(state)


def _rates_to_plain(key):
    if key is None:
        return None
    total, each = key
    return [[total.omega, total.gamma], [[r.omega, r.gamma] for r in each]]


def _rates_from_plain(plain):
    if plain is None:
        return None
    (omega, gamma), each = plain
    return Rates(float(omega), float(gamma)), tuple(Rates(float(o), float(g)) for o, g in each)


def _parameter_hint(theirs, ours) -> str:
    """ "(parameters that differ: a=1 there, 2 here; ...)" for two nested parameter dicts."""
    if not theirs or not ours:
        return ""
    from fx.params import flatten

    a, b = flatten(theirs), flatten(ours)
    differ = [
        f"{key}={a.get(key)!r} there, {b.get(key)!r} here"
        for key in sorted(set(a) | set(b))
        if a.get(key) != b.get(key)
    ]
    return f" (parameters that differ: {'; '.join(differ[:4])}{' ...' if len(differ) > 4 else ''})" if differ else ""


# ---------------------------------------------------------------------- files
def check_output(path, create_folder: bool = False) -> None:
    """OutputError, before any work, when a snapshot cannot be written to `path` (create_folder: a
    missing folder that could be made is fine)."""
    check_not_folder(path, "snap.npz")  # before the extension: a folder's name has none to speak of
    if Path(path).suffix.lower() != ".npz":
        raise OutputError(f"snapshot file {str(path)!r} must end in .npz")
    check_folder(path, create=create_folder)


def save(snap: Snapshot, path) -> Path:
    """Write `snap` to `path` (.npz), atomically: a complete file or none, never a partial one."""
    path = Path(path)
    check_output(path)
    arrays = {
        f"{name}/{column}": values for name, pool in snap.pools.items() for column, values in pool.columns.items()
    }
    header = {
        "format": FORMAT,
        "meta": snap.meta,
        "counters": snap.counters,
        "pools": {
            name: {
                "next_id": p.next_id,
                "capacity": p.capacity,
                "optional": list(p.optional),
                "columns": list(p.columns),
            }
            for name, p in snap.pools.items()
        },
        "simulations": [dict(dataclasses.asdict(s), rates=_rates_to_plain(s.rates)) for s in snap.simulations],
    }
    arrays[_META_KEY] = np.array(json.dumps(header))
    with atomic(path) as temp, open(temp, "wb") as stream:
        np.savez_compressed(stream, **arrays)
    return path


def load(path) -> Snapshot:
    """Read a snapshot written by save(); ParameterError naming the file if it is not one."""
    path = Path(path)
    if not path.is_file():
        raise ParameterError(f"snapshot file {str(path)!r} does not exist")
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {key: data[key] for key in data.files}
    except Exception as error:  # numpy raises several kinds for a file that is not an npz
        raise ParameterError(
            f"snapshot file {str(path)!r} is not a readable .npz file ({type(error).__name__})"
        ) from None
    if _META_KEY not in arrays:
        raise ParameterError(f"{str(path)!r} is an .npz file but not an fx snapshot (no {_META_KEY!r} entry)")
    header = json.loads(str(arrays.pop(_META_KEY)))
    if header.get("format", 0) > FORMAT:
        raise ParameterError(f"snapshot file {str(path)!r} has format {header['format']}; this fx reads up to {FORMAT}")
    pools = {}
    for name, info in header["pools"].items():
        missing = [c for c in info["columns"] if f"{name}/{c}" not in arrays]
        if missing:
            raise ParameterError(f"snapshot file {str(path)!r} is incomplete: pool {name!r} lacks {missing}")
        pools[name] = PoolState(
            columns={c: arrays[f"{name}/{c}"] for c in info["columns"]},
            next_id=info["next_id"],
            capacity=info["capacity"],
            optional=tuple(info["optional"]),
        )
    sims = tuple(
        SimulationState(
            steps_done=s["steps_done"],
            substeps=s["substeps"],
            rates=_rates_from_plain(s["rates"]),
            pending=s["pending"],
        )
        for s in header["simulations"]
    )
    return Snapshot(pools=pools, simulations=sims, counters=header["counters"], meta=header["meta"])
