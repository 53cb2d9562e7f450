"""The same scene, preset, parameters and seed give a bit-identical state on every run and every
thread count; another seed gives another state."""

import subprocess
import sys
from pathlib import Path

import numpy as np

import effects

SEED = 1

SCRIPT = Path(__file__).with_name("determinism_run.py")


def start(threads: int, *seeds) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, str(SCRIPT), str(threads), *map(str, seeds)],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        cwd=SCRIPT.parent,
    )


def digests(*processes) -> list:
    """Each process's output lines (they run side by side: each has its own Taichi runtime)."""
    out = []
    for process in processes:
        stdout, stderr = process.communicate(timeout=300)
        assert process.returncode == 0, stderr
        out.append(stdout.strip().splitlines())
    return out


def test_state_is_bit_identical_across_runs_and_thread_counts():
    (one,), (two,), (eight,), (eight_again,) = digests(start(1), start(2), start(8), start(8))  # 8: the default here
    assert len(one) == 64
    assert one == two == eight == eight_again


def test_presets_are_bit_identical_across_thread_counts_and_differ_by_seed():
    presets = len(effects.names())
    one, both = digests(start(1, SEED), start(8, SEED, SEED + 1))
    eight, other = both[:presets], both[presets:]
    assert len(one) == presets
    assert one == eight
    for line, other_line in zip(one, other):
        assert line.split()[2] != other_line.split()[2], line.split()[0]


def test_adding_an_emitter_does_not_reshuffle_another():
    import fx
    from fx.emitters import Birth, Emitter, Shape, Velocity

    def fire(with_second: bool):
        pool = fx.Particles(400, columns=["tint"])
        first = Emitter(
            pool,
            "first",
            key=1,
            seed=9,
            rate=120.0,
            shape=Shape.ball((0, 0, 0), 1.0),
            velocity=Velocity(spread=40.0, speed=(1, 3)),
            birth=Birth(life=(0.5, 2.0), tints=((1, 0, 0), (0, 1, 0))),
        )
        emitters = [first]
        if with_second:  # another emitter into the same pool, spawning first
            emitters.insert(
                0,
                Emitter(
                    pool,
                    "second",
                    key=2,
                    seed=9,
                    rate=90.0,
                    shape=Shape.box((0, 0, 0), (1, 1, 1)),
                    velocity=Velocity(speed=(0, 1)),
                ),
            )
        ids = []
        for frame in range(10):
            for emitter in emitters:
                spawned = emitter.emit(frame / 30, 1 / 30)
                if emitter is first:
                    ids.extend(spawned)
        state = pool.state()
        rows = np.isin(state["id"], ids)
        return {name: state[name][rows] for name in ("pos", "vel", "life", "tint")}

    alone, together = fire(False), fire(True)
    assert len(alone["pos"]) == 40
    for name in alone:
        np.testing.assert_array_equal(alone[name], together[name])
