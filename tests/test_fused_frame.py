"""A frame fused into one launch (StepProgram.frame) is the per-substep kernels' arithmetic: the same
bits whether its slots run one after another or on the thread pool, with springs or without."""

import numpy as np
import pytest

import effects
import fx
from fx.state import SERIAL_BELOW, THREAD_BLOCK, frame_serial


def states(scene) -> dict:
    return {f"{name}.{k}": v for name, pool in scene.pools().items() for k, v in pool.state().items()}


def run(scene, frames: int, configure) -> dict:
    for sim in scene.simulations:
        configure(sim)
    for _ in range(frames):
        scene.advance()
    return states(scene)


def assert_same_bits(a: dict, b: dict) -> None:
    assert a.keys() == b.keys()
    for key in a:
        assert np.array_equal(a[key], b[key], equal_nan=True), key


def per_substep(sim):
    sim.configure(fused=False)
    assert not sim.fused_frames


def fused(serial: bool):
    def configure(sim):
        assert sim.fused_frames  # the scenes below are small enough to fuse
        sim.configure(serial=serial)
        assert sim.frame_serial is serial

    return configure


def test_confetti_s_fused_frames_are_its_per_substep_kernels_on_one_thread_or_many():
    # tumbling flakes (rotation), drag by orientation, a floor they land on: 48 substeps a frame
    build = lambda: effects.build("confetti", sets=["cannon.count=300"]).scene  # noqa: E731
    sim = build().simulations[0]
    assert sim.particles.capacity > THREAD_BLOCK and not sim.frame_serial  # more than one thread's block
    reference = run(build(), 40, per_substep)
    assert_same_bits(run(build(), 40, fused(False)), reference)
    assert_same_bits(run(build(), 40, fused(True)), reference)


def dying_scene() -> fx.Scene:
    """2,000 particles of lives from 0.05 to 1.5 s under gravity, drag and a floor, 12 substeps a
    frame: deaths in the middle of frames, on the thread pool."""
    rng = np.random.default_rng(3)
    p = fx.Particles(capacity=2000)
    p.add(
        pos=rng.uniform(-1.0, 1.0, (2000, 3)) + (0.0, 2.0, 0.0),
        vel=rng.normal(0.0, 3.0, (2000, 3)),
        mass=rng.uniform(0.5, 2.0, 2000),
        life=rng.uniform(0.05, 1.5, 2000),
    )
    floor = fx.PlaneWall(point=(0.0, 0.0, 0.0), normal=(0, 1, 0), stiffness=2e3, damping=20.0, friction=0.5)
    sim = fx.Simulation(
        p, forces=[fx.Gravity(), fx.Drag(0.05), floor], integrator=fx.SymplecticEuler(), dt=1 / 30, min_substeps=12
    )
    return fx.Scene([sim], [])


def test_fused_frames_with_deaths_mid_frame_are_the_per_substep_kernels():
    scene = dying_scene()
    assert not scene.simulations[0].frame_serial
    reference = run(dying_scene(), 30, per_substep)
    assert 0 < len(reference["particles.id"]) < 2000  # some died, some live
    assert_same_bits(run(dying_scene(), 30, fused(False)), reference)
    assert_same_bits(run(dying_scene(), 30, fused(True)), reference)


def chain_scene() -> fx.Scene:
    """A hanging chain of 40 on springs with drag: the fused frame's substep-by-substep path."""
    p = fx.Particles(capacity=40)
    p.add(pos=[[0.02 * k, -0.05 * k, 0.0] for k in range(40)], mass=0.01, pinned=[k == 0 for k in range(40)])
    chain = fx.Springs([(k, k + 1) for k in range(39)], rest=0.05, ks=40.0, kd=0.01)
    sim = fx.Simulation(p, forces=[fx.Gravity(), chain, fx.Drag(0.001)], dt=1 / 30, substeps=20)
    return fx.Scene([sim], [])


def test_a_spring_chain_s_fused_frames_are_its_per_substep_kernels():
    reference = run(chain_scene(), 30, per_substep)
    assert_same_bits(run(chain_scene(), 30, fused(True)), reference)


@pytest.mark.parametrize(
    "capacity, floor, serial",
    [
        (SERIAL_BELOW - 1, 1, True),  # a substep a frame: as the per-substep kernels choose
        (SERIAL_BELOW // 8, 8, False),  # enough work at the floor
        (SERIAL_BELOW // 8 - 1, 8, True),
        (THREAD_BLOCK, 48, True),  # one thread's block at most: the pool would run it on one thread
        (THREAD_BLOCK + 1, 48, False),
    ],
)
def test_a_fused_frame_takes_the_thread_pool_from_enough_slot_substeps_at_its_floor(capacity, floor, serial):
    assert frame_serial(capacity, floor) is serial
