"""Arenas hand out ranges of shared fields: a range handed out before is cleared for its next pool."""

import gc

import numpy as np

import fx


def test_a_reused_range_holds_no_particle_of_the_pool_before():
    columns = ["coupling"]  # a kind of arena no other test makes
    first = fx.Particles(capacity=64, columns=columns)
    arena, base = first.arena, first.base
    first.add(pos=np.zeros((40, 3)), mass=1.0)
    assert first.count == 40 and first.state()["id"].max() == 39
    del first
    gc.collect()  # the pool is given back to its arena
    second = fx.Particles(capacity=64, columns=columns)
    assert (second.arena, second.base) == (arena, base)  # the same slots again
    assert second.count == 0 and len(second.state()["id"]) == 0  # no live slot left from the first
    second.add(pos=np.ones((3, 3)), mass=1.0)
    state = second.state()
    assert second.count == 3 and sorted(state["id"]) == [0, 1, 2]
    np.testing.assert_array_equal(state["pos"], np.ones((3, 3)))
