"""The frame loop (fx.Scene): emitters emit by themselves, triggers fire on deaths, crossings and
flight, counters are named, a pre-roll runs before frame 0, and simulating loads no renderer."""

import subprocess
import sys

import numpy as np
import pytest

import fx
from fx.emitters import Birth, Burst, Emitter, Flight, Shape, Velocity
from fx.triggers import OnCollision, OnDeath, Trail

G = (0.0, -10.0, 0.0)


def falling(capacity=64, name="drops"):
    pool = fx.Particles(capacity, columns=["tint"], name=name)
    return pool, fx.Simulation(pool, forces=[fx.Gravity(G)], integrator=fx.Exponential(), dt=1 / 30)


def test_emitters_handed_to_a_scene_emit_every_frame_by_themselves():
    pool, sim = falling()
    rain = Emitter(pool, "rain", key=1, rate=60.0, birth=Birth(life=(10.0, 10.0)), flight=Flight(G))
    scene = fx.Scene([sim], [rain])
    for _ in range(15):
        scene.advance()
    assert rain.spawned == 30 == pool.count  # 60/s for 0.5 s, no hook written
    assert scene.counters() == {
        "frame": 15,
        "emitter.rain.spawned": 30,
        "emitter.rain.dropped": 0,
        "emitter.rain.carry": rain.counters()["carry"],
    }


def test_a_snapshot_restores_emitters_by_name_and_refuses_other_emitters():
    pool, sim = falling()
    make = lambda name: Emitter(pool, name, key=1, rate=45.0, birth=Birth(life=(10.0, 10.0)))  # noqa: E731
    scene = fx.Scene([sim], [make("rain")])
    for _ in range(4):
        scene.advance()
    snap = scene.snapshot()
    scene.advance()
    scene.restore(snap)
    assert scene.emitter("rain").counters() == {"spawned": 6, "dropped": 0, "carry": 0.0}
    other = fx.Scene([sim], [make("snow")])
    with pytest.raises(fx.ParameterError, match=r"it has emitters \['rain'\], this scene has \['snow'\]"):
        other.restore(snap)
    with pytest.raises(fx.ParameterError, match="emitter name 'rain' is used twice"):
        fx.Scene([sim], [make("rain"), make("rain")])


def test_children_are_born_where_and_when_their_parent_died():
    # a parent thrown up at 10 m/s lives 0.45 s; under gravity it is at 10 t - 5 t^2 then (3.4875 m),
    # moving at 10 - 10 t = 5.5 m/s; its 8 children start there and fly on for the rest of the frame
    parents, parent_sim = falling(name="parents")
    children, child_sim = falling(name="children")
    thrower = Emitter(
        parents,
        "parents",
        key=1,
        bursts=[Burst(time=0.0, count=1)],
        velocity=Velocity(speed=(10.0, 10.0)),
        birth=Birth(life=(0.45, 0.45)),
        flight=Flight(G),
    )
    burst = Emitter(
        children,
        "children",
        key=2,
        birth=Birth(life=(5.0, 5.0)),
        flight=Flight(G),
        triggers=[OnDeath(parents, 8, inherit=1.0, flight=Flight(G))],
    )
    scene = fx.Scene([parent_sim, child_sim], [thrower, burst])
    for _ in range(14):  # t = 0.4667 s: the parent died 1/60 s ago
        scene.advance()
    state = children.state()
    assert parents.count == 0 and len(state["id"]) == 8
    since = 14 / 30 - 0.45
    height = 3.4875 + 5.5 * since - 5.0 * since**2
    np.testing.assert_allclose(state["pos"][:, 1], height, atol=1e-5)
    np.testing.assert_allclose(state["vel"][:, 1], 5.5 - 10.0 * since, atol=1e-5)
    np.testing.assert_allclose(state["age"], since, atol=1e-6)


def test_a_crossing_retires_the_parent_and_spawns_on_the_plane():
    drops, sim = falling(name="drops")
    splashes = fx.Particles(64, columns=["tint"], name="splashes")
    dropper = Emitter(
        drops,
        "drops",
        key=1,
        bursts=[Burst(time=0.0, count=3)],
        shape=Shape.box((0, 1, 0), (2, 0, 2)),
        birth=Birth(life=(10.0, 10.0)),
        flight=Flight(G),
    )
    splash = Emitter(
        splashes,
        "splashes",
        key=2,
        velocity=Velocity(spread=30.0, speed=(1.0, 1.0)),
        birth=Birth(life=(0.05, 0.05)),
        triggers=[OnCollision(drops, 4)],
    )
    scene = fx.Scene([sim, fx.Simulation(splashes, forces=[], dt=1 / 30)], [splash, dropper])
    for _ in range(14):  # 1 m at g = 10 m/s^2 takes 0.447 s: the 14th frame's end is 0.467 s
        scene.advance()
    assert drops.count == 0 and splash.spawned == 12
    state = splashes.state()
    assert np.all(np.abs(state["pos"][:, 1] - state["vel"][:, 1] * state["age"]) < 1e-5)  # born on y = 0
    np.testing.assert_allclose(state["age"], 14 / 30 - np.sqrt(0.2), atol=0.01)  # straight-line back-fly


def test_a_trail_is_born_along_its_parent_path_evenly_in_time():
    rockets, sim = falling(name="rockets")
    trails = fx.Particles(256, name="trails")
    up = Emitter(
        rockets,
        "rockets",
        key=1,
        bursts=[Burst(time=0.0, count=1)],
        velocity=Velocity(speed=(20.0, 20.0)),
        birth=Birth(life=(10.0, 10.0)),
        flight=Flight(G),
    )
    trail = Emitter(
        trails, "trails", key=2, birth=Birth(life=(10.0, 10.0)), triggers=[Trail(rockets, rate=90.0, flight=Flight(G))]
    )
    scene = fx.Scene([sim, fx.Simulation(trails, forces=[], dt=1 / 30)], [up, trail])
    for _ in range(5):
        scene.advance()
    ages = np.sort(trails.state()["age"])
    assert len(ages) == 15  # three a frame for five frames, none before the rocket was born
    np.testing.assert_allclose(np.diff(ages), 1 / 90, atol=1e-6)


def test_a_prewarm_runs_before_frame_zero():
    pool, sim = falling()
    rain = Emitter(pool, "rain", key=1, rate=30.0, birth=Birth(life=(100.0, 100.0)))
    scene = fx.Scene([sim], [rain], prewarm=1.0)
    assert scene.frame == 0 and scene.time == 0.0 and pool.count == 30 and sim.steps_done == 30


def test_simulating_a_preset_loads_no_renderer(tmp_path):
    script = (
        "import sys, effects, fx\n"
        "effect = effects.build('fireworks', {'burst.count': 20})\n"
        "for _ in range(3): effect.scene.advance()\n"
        f"fx.save(effect.scene.snapshot(), {str(tmp_path / 'a.npz')!r})\n"
        "from fx import cli\n"
        f"assert cli.main(['snapshot', 'rain', '--frame', '2', '-o', {str(tmp_path / 'b.npz')!r}]) == 0\n"
        "print(sorted(m for m in sys.modules if m == 'render' or m.startswith('render.')))\n"
    )
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().splitlines()[-1] == "[]"
