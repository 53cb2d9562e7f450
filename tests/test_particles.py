"""Particles: ids, ordering, optional columns and capacity."""

import numpy as np
import pytest

import fx


def test_add_returns_ids_and_state_is_ordered_by_id():
    p = fx.Particles(capacity=8)
    first = p.add(pos=np.arange(9.0).reshape(3, 3))
    second = p.add(pos=[[10, 10, 10]], vel=[1, 2, 3], mass=2.5)
    assert first.tolist() == [0, 1, 2] and second.tolist() == [3]
    state = p.state()
    assert state["id"].tolist() == [0, 1, 2, 3]
    np.testing.assert_array_equal(state["pos"][:3], np.arange(9.0).reshape(3, 3))
    np.testing.assert_array_equal(state["vel"][3], [1, 2, 3])
    np.testing.assert_array_equal(state["mass"], [1, 1, 1, 2.5])
    assert set(state) == {"id", "pos", "vel", "mass", "pinned", "age", "life"}
    assert p.count == 4 and p.capacity == 8


def test_optional_columns_are_allocated_only_when_asked_for():
    plain = fx.Particles(capacity=2)
    assert plain.extra == {}
    p = fx.Particles(capacity=2, columns=("color", "size", "orientation", "angvel"))
    p.add(pos=[[0, 0, 0], [1, 1, 1]], color=[[1, 0, 0], [0, 1, 0]], size=0.5)
    state = p.state()
    np.testing.assert_array_equal(state["color"], [[1, 0, 0], [0, 1, 0]])
    np.testing.assert_array_equal(state["size"], [0.5, 0.5])
    np.testing.assert_array_equal(state["orientation"], [[1, 0, 0, 0]] * 2)  # identity by default
    np.testing.assert_array_equal(state["angvel"], np.zeros((2, 3)))


def test_a_full_pool_refuses_and_adds_nothing():
    p = fx.Particles(capacity=3)
    p.add(pos=np.zeros((2, 3)))
    with pytest.raises(fx.CapacityError, match="cannot add 2 particles: 1 of capacity 3"):
        p.add(pos=np.zeros((2, 3)))
    assert p.count == 2
    assert p.add(pos=np.zeros((1, 3))).tolist() == [2]


def test_load_writes_every_slot_and_the_next_id_and_bumps_the_version():
    a = fx.Particles(capacity=4, columns=["color"])
    a.add(pos=np.arange(9.0).reshape(3, 3), color=[0.5, 0.25, 1.0])
    a.retire([1])  # a free slot between live ones
    assert a.next_id == 3
    columns = a.core_arrays()
    columns["color"] = a.array("color")
    b = fx.Particles(capacity=4, columns=["color"])
    b.add(pos=np.ones((4, 3)))
    version = b.version
    b.load(columns, a.next_id)
    assert b.version != version and b.next_id == 3
    for name, values in a.state().items():
        np.testing.assert_array_equal(b.state()[name], values)
    assert b.add(pos=[[0, 0, 0]]).tolist() == [3]  # into the free slot, with the loaded next id
    with pytest.raises(fx.ParameterError, match=r"next_id=-1 is not allowed"):
        b.load(columns, -1)


def test_changing_masses_or_the_live_set_through_update_bumps_the_version():
    p = fx.Particles(capacity=2)
    p.add(pos=np.zeros((2, 3)))
    version = p.version
    p.update([0], pos=[[1, 0, 0]], vel=[[0, 1, 0]], age=[0.5])
    assert p.version == version
    for change in (dict(mass=[2.0]), dict(inv_mass=[0.5]), dict(alive=[0]), dict(id=[7])):
        p.update([1], **change)
        assert p.version != version, change
        version = p.version
