"""A test effect for the studio: two beads on a spring stepped once a frame, so a stiff spring is
refused with a StabilityError (the page must show its message), and a fault a buggy effect file has."""

import numpy as np

import fx
from fx.params import Params, field


class WobblyParams(Params):
    ks: float = field(20.0, "spring stiffness", "N/m", gt=0.0, le=1e9)
    drop: float = field(0.3, "how far the free bead starts below its rest place", "m", ge=0.0, le=2.0)
    fail: int = field(0, "1: the scene builder raises, as a bug in an effect file would", ge=0, le=1)


def scene(params, seed=0, fps=30.0, integrator=None):
    if params.fail:
        raise KeyError("no such bead")
    beads = fx.Particles(2, name="beads")
    beads.add(
        pos=np.array([[0.0, 0.0, 0.0], [0.0, -0.2 - params.drop, 0.0]]), mass=0.01, pinned=np.array([True, False])
    )
    spring = fx.Springs([(0, 1)], rest=0.2, ks=params.ks, kd=0.001)
    sim = fx.Simulation(beads, forces=[spring, fx.Gravity()], dt=1 / fps, substeps=1)
    return fx.Scene([sim], [], fps=fps)


def view(params, scene):
    import render

    beads = render.Points(scene.pools()["beads"], color=(1.0, 0.8, 0.4), energy=4.0, radius=0.03)
    return render.View([beads], render.Camera(eye=(0.0, -0.3, 1.5), target=(0.0, -0.3, 0.0)), render.Look(bloom=0.0))


PRESET = fx.Preset(
    name="wobbly", summary="two beads on a spring", params=WobblyParams, scene=scene, view=view, frames=12
)
