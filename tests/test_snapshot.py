"""Snapshots: resume bit for bit (in memory and through a file), metadata, what does not fit,
and compare() matching particles by id."""

import json

import numpy as np
import pytest
import regression_cases

import effects
import fx
from fx.errors import OutputError, ParameterError


@pytest.mark.parametrize("name", effects.names())
def test_resuming_a_saved_snapshot_continues_bit_identical(name, tmp_path):
    case = regression_cases.case(name)  # resume_at: before bursts, landings, ...
    straight = regression_cases.build(name).scene
    for _ in range(case.resume_at):
        straight.advance()
    path = fx.save(straight.snapshot(), tmp_path / "mid.npz")
    for _ in range(case.resume_at, max(case.frames)):
        straight.advance()

    resumed = regression_cases.build(name).scene
    resumed.restore(fx.load(path))
    for _ in range(case.resume_at, max(case.frames)):
        resumed.advance()
    report = fx.compare(resumed.snapshot(), straight.snapshot())
    report.assert_equal()
    assert sum(p.compared for p in report.pools) > 20 and report.pools[0].columns[0].max_abs == 0.0
    assert [e.counters() for e in resumed.emitters] == [e.counters() for e in straight.emitters]


def test_a_snapshot_records_what_made_it(tmp_path):
    scene = effects.build("rain", {"drops.rate": 200.0}, seed=4).scene
    for _ in range(3):
        scene.advance()
    meta = fx.load(fx.save(scene.snapshot(), tmp_path / "r.npz")).meta
    assert meta["preset"] == "rain" and meta["seed"] == 4 and meta["frame"] == 3
    assert meta["parameters"]["drops"]["rate"] == 200.0
    assert meta["time"] == pytest.approx(0.1) and meta["dt"] == pytest.approx(1 / 30)
    assert meta["integrator"] == ["exponential", "exponential"] and meta["substeps"] == [1, 1]
    assert meta["precision"] == "f32" and meta["arch"] and meta["fx_version"] == fx.__version__


def test_a_simulation_snapshot_round_trips_through_a_file_exactly(tmp_path):
    p = fx.Particles(50, columns=["color"])
    rng = np.random.default_rng(0)
    p.add(
        pos=rng.normal(size=(30, 3)),
        vel=rng.normal(size=(30, 3)),
        life=rng.uniform(0.2, 2, 30),
        color=rng.uniform(size=(30, 3)),
    )
    sim = fx.Simulation(p, forces=[fx.Gravity(), fx.Drag(0.1, quadratic=0.05)], dt=1 / 30)
    sim.run(10)  # some particles have retired: free slots in the middle
    snap = sim.snapshot()
    back = fx.load(fx.save(snap, tmp_path / "s.npz"))
    for name, column in snap.pools["particles"].columns.items():
        np.testing.assert_array_equal(back.pools["particles"].columns[name], column)
    sim.run(5)
    after = sim.state()
    sim.restore(back)
    sim.run(5)
    for name in after:
        np.testing.assert_array_equal(sim.state()[name], after[name])


def test_restoring_into_a_scene_it_does_not_fit_says_what_differs():
    rain = effects.build("rain", {"drops.rate": 200.0}, seed=1).scene.snapshot()
    fireworks = effects.build("fireworks", {"burst.count": 60}, seed=1).scene
    with pytest.raises(ParameterError, match=r"it is of preset 'rain', this scene is 'fireworks'"):
        fireworks.restore(rain)
    small = effects.build("fireworks", {"burst.count": 60}, seed=1).scene.snapshot()
    bigger = effects.build("fireworks", {"burst.count": 80}, seed=1).scene
    with pytest.raises(
        ParameterError, match=r"pool 'sparks' has capacity 784 there, 1024 here.*burst\.count=60 there, 80 here"
    ):
        bigger.restore(small)
    with pytest.raises(ParameterError, match=r"it steps dt=0.0333333 s \(fps 30\), this one dt=0.0166667 s \(fps 60\)"):
        effects.build("rain", {"drops.rate": 200.0}, seed=1, fps=60).scene.restore(rain)
    plain = fx.Simulation(fx.Particles(8), dt=0.1).snapshot()
    coloured = fx.Simulation(fx.Particles(8, columns=["color"]), dt=0.1)
    with pytest.raises(ParameterError, match=r"columns \[\] there, \['color'\] here"):
        coloured.restore(plain)


def test_load_refuses_what_is_not_a_snapshot(tmp_path):
    with pytest.raises(ParameterError, match="does not exist"):
        fx.load(tmp_path / "missing.npz")
    (tmp_path / "text.npz").write_text("hello")
    with pytest.raises(ParameterError, match="is not a readable .npz file"):
        fx.load(tmp_path / "text.npz")
    np.savez(tmp_path / "other.npz", a=np.zeros(3))
    with pytest.raises(ParameterError, match="not an fx snapshot"):
        fx.load(tmp_path / "other.npz")
    p = fx.Particles(4)
    path = fx.save(fx.Simulation(p, dt=0.1).snapshot(), tmp_path / "future.npz")
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    header = json.loads(str(arrays["fx_snapshot"]))
    header["format"] = 99
    arrays["fx_snapshot"] = np.array(json.dumps(header))
    np.savez(path, **arrays)
    with pytest.raises(ParameterError, match="has format 99; this fx reads up to 1"):
        fx.load(path)


def test_save_is_atomic_and_refuses_bad_paths(tmp_path):
    snap = fx.Simulation(fx.Particles(4), dt=0.1).snapshot()
    with pytest.raises(OutputError, match="must end in .npz"):
        fx.save(snap, tmp_path / "s.json")
    with pytest.raises(OutputError, match="does not exist"):
        fx.save(snap, tmp_path / "no" / "s.npz")
    target = tmp_path / "s.npz"
    target.write_bytes(b"old")
    fx.save(snap, target)
    assert fx.load(target).pools["particles"].capacity == 4
    assert [f.name for f in tmp_path.iterdir()] == ["s.npz"]  # replaced, no temporary left


def test_compare_matches_by_id_not_slot_and_names_the_first_ids():
    first, then = np.arange(12.0).reshape(4, 3), np.array([[10.0, 0, 0], [20.0, 0, 0]])

    def pool_after_retiring(gone):
        p = fx.Particles(8)
        p.add(pos=first)  # ids 0..3 in slots 0..3
        p.retire([gone])
        p.add(pos=then)  # ids 4, 5: id 4 takes the freed slot, so the two pools differ slot by slot
        return p

    a, b = pool_after_retiring(1), pool_after_retiring(0)
    report = fx.compare(fx.Simulation(a, dt=0.1).snapshot(), fx.Simulation(b, dt=0.1).snapshot())
    pool = report.pools[0]
    assert pool.only_in_a == (0,) and pool.only_in_b == (1,) and pool.compared == 4
    assert all(c.max_abs == 0.0 for c in pool.columns)  # ids 2..5 match although id 4 sits in slot 1 vs 0
    b.update(b.slots_of([5, 3]), pos=np.array([[20.0, 0, 1e-3], [9.0, 12.0, 11.0]]))
    pool = fx.compare(fx.Simulation(a, dt=0.1).snapshot(), fx.Simulation(b, dt=0.1).snapshot()).pools[0]
    position = next(c for c in pool.columns if c.column == "pos")
    assert position.first_ids == (3, 5) and position.count == 2 and position.max_abs == pytest.approx(2.0)
    assert "only in b" in str(report) and not report.equal


def test_compare_tolerance_follows_isclose_and_nan_equals_only_nan():
    def snap_with(values):
        p = fx.Particles(4)
        p.add(pos=np.zeros((4, 3)))
        snap = fx.Simulation(p, dt=0.1).snapshot()
        snap.pools["particles"].columns["pos"][:, 0] = values  # a NaN cannot be added, but can be stored
        return snap

    ref = snap_with([1.0, 2.0, 100.0, np.nan])
    assert fx.compare(ref, ref).equal
    near = snap_with([1.0 + 1e-3, 2.0, 100.5, np.nan])
    assert not fx.compare(near, ref).equal
    assert fx.compare(near, ref, atol=1.1e-3, rtol=0.005).equal  # 100.5: 0.5 <= 1.1e-3 + 0.005 * 100
    assert not fx.compare(near, ref, atol=1.1e-3, rtol=0.004).equal
    pos = next(c for c in fx.compare(near, ref).pools[0].columns if c.column == "pos")
    assert pos.max_abs == pytest.approx(0.5) and pos.max_rel == pytest.approx(0.005) and pos.first_ids == (0, 2)
    number = snap_with([1.0, 2.0, 100.0, 5.0])
    assert not fx.compare(number, ref, atol=1e9).equal  # NaN against a number never matches


def test_restore_keeps_a_fixed_substep_count_and_takes_back_an_automatic_one():
    # a fixed count is configuration: one start state runs at many counts (the bench does this);
    # an automatic count is state: chosen from the rates the snapshot recorded
    def simulation(substeps):
        p = fx.Particles(capacity=2)
        p.add(pos=[[0, 0, 0], [1, 0, 0]], mass=0.1)
        return fx.Simulation(p, forces=[fx.Springs([(0, 1)], rest=1.0, ks=400.0)], dt=1 / 30, substeps=substeps)

    fixed = simulation(4)
    start = fixed.snapshot()
    fixed.configure(substeps=16)
    fixed.restore(start)
    assert fixed.substeps == 16
    fixed.step()
    assert fixed.substeps == 16

    auto = simulation("auto")
    chosen = auto.substeps
    snap = auto.snapshot()
    auto.substeps = chosen + 5  # as if its rates had changed since: a restore takes the snapshot's count back
    auto.restore(snap)
    assert auto.substeps == chosen > 1


def test_a_stepping_state_carries_over_to_a_fresh_simulation():
    def simulation():
        p = fx.Particles(capacity=2)
        p.add(pos=[[0, 0, 0], [1, 0, 0]], mass=0.1)
        return fx.Simulation(p, forces=[fx.Springs([(0, 1)], rest=0.5, ks=400.0), fx.Gravity()], dt=1 / 30)

    first = simulation()
    first.run(7)
    state = first.stepping_state()
    assert state.steps_done == 7 and state.substeps == first.substeps > 1 and not state.pending
    total, each = state.rates  # the rates the substeps were chosen for: the total and one per force
    assert total.omega == first.stability().omega > 0 and len(each) == 2
    second = simulation()
    second.particles.load(first.snapshot().pools["particles"].columns, first.particles.next_id)
    second.load_stepping_state(state)
    assert second.stepping_state() == state and second.time == first.time
    first.run(5)
    second.run(5)
    np.testing.assert_array_equal(second.state()["pos"], first.state()["pos"])
