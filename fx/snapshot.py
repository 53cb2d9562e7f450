"""Snapshots: the complete state of a simulation at one moment, to restore bit for bit.

A Snapshot is a record: every column of the pool over all slots (free slots included, so
restoring reproduces the slot layout and hence the exact float sums), the pool's next id and
the simulation's step count.
"""

import dataclasses

import numpy as np


@dataclasses.dataclass(frozen=True)
class Snapshot:
    """columns: name -> (capacity, ...) array; next_id: the pool's next spawn index;
    steps_done: completed steps of dt; capacity and the optional column names identify the pool."""

    columns: dict
    next_id: int
    steps_done: int
    capacity: int
    optional: tuple


def take(sim) -> Snapshot:
    p = sim.particles
    columns = p.core_arrays()
    columns.update({name: p.extra[name].to_numpy() for name in p.columns})
    return Snapshot(columns=columns, next_id=p._next_id, steps_done=sim.steps_done,
                    capacity=p.capacity, optional=p.columns)


def restore(sim, snap: Snapshot) -> None:
    from fx.errors import ParameterError

    p = sim.particles
    if snap.capacity != p.capacity or tuple(snap.optional) != p.columns:
        raise ParameterError(
            f"snapshot does not fit this pool: snapshot capacity {snap.capacity}, columns {list(snap.optional)}; "
            f"pool capacity {p.capacity}, columns {list(p.columns)}"
        )
    p.write(np.arange(p.capacity), snap.columns)
    p._next_id = snap.next_id
    p.version += 1
    sim.steps_done = snap.steps_done
