"""A frame fused into one launch (StepProgram.frame) is the per-substep kernels' arithmetic: the same
bits whether its slots run one after another or on the thread pool, with springs or without."""

import numpy as np
import pytest

import effects
import fx
from fx.state import SERIAL_BELOW, frame_serial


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
    # tumbling flakes (rotation), drag by orientation, a floor they land on, deaths: 48 substeps a frame
    build = lambda: effects.build("confetti", sets=["cannon.count=120"]).scene  # noqa: E731
    assert not build().simulations[0].frame_serial  # 256 slots x 48 substeps: on the thread pool
    reference = run(build(), 40, per_substep)
    assert_same_bits(run(build(), 40, fused(False)), reference)
    assert_same_bits(run(build(), 40, fused(True)), reference)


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
    "capacity, substeps, serial",
    [(SERIAL_BELOW - 1, 1, True), (SERIAL_BELOW // 48, 48, True), (SERIAL_BELOW // 48 + 1, 48, False)],
)
def test_a_fused_frame_takes_the_thread_pool_from_enough_slot_substeps(capacity, substeps, serial):
    assert frame_serial(capacity, substeps) is serial
