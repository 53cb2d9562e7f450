"""The two worked examples of docs/design.md's Forces, with the arithmetic redone by hand.

Particle under gravity, x0 = (-2, 0), v0 = (0, 3), g = (0, -5), m = 1, explicit Euler, dt = 0.5:
    t = 0.5: x = (-2, 0 + 0.5*3) = (-2, 1.5),   v = (0, 3 + 0.5*(-5)) = (0, 0.5)
    t = 1.0: x = (-2, 1.5 + 0.5*0.5) = (-2, 1.75), v = (0, 0.5 + 0.5*(-5)) = (0, -2)
v = (0, 1.5) at t = 0.5 is an easy slip here (3 - 2.5 = 0.5): the t = 1.0 result (-2, 1.75), (0, -2) only
follows from v = (0, 0.5), which is what the method computes.

Two particles on a spring, r = 1, ks = 1, P1 - P2 = (-2, 0): |dx| = 2, dx/|dx| = (-1, 0),
    f1 = -1 * (2 - 1) * (-1, 0) = (1, 0),  f2 = -f1 = (-1, 0)
(the stretched spring pulls P1 toward P2 and P2 toward P1).
"""

import numpy as np
from helpers import net_forces

import fx


def test_particle_under_gravity_two_euler_steps():
    p = fx.Particles(capacity=1)
    p.add(pos=[[-2, 0, 0]], vel=[[0, 3, 0]], mass=1.0)
    sim = fx.Simulation(p, forces=[fx.Gravity((0, -5, 0))], integrator=fx.Euler(), dt=0.5)

    sim.step()
    state = sim.state()
    assert sim.time == 0.5
    np.testing.assert_array_equal(state["pos"], [[-2.0, 1.5, 0.0]])
    np.testing.assert_array_equal(state["vel"], [[0.0, 0.5, 0.0]])

    sim.step()
    state = sim.state()
    assert sim.time == 1.0
    np.testing.assert_array_equal(state["pos"], [[-2.0, 1.75, 0.0]])
    np.testing.assert_array_equal(state["vel"], [[0.0, -2.0, 0.0]])


def test_two_particles_on_a_spring():
    f = net_forces([fx.Springs([(0, 1)], rest=1.0, ks=1.0)], pos=[[0, 0, 0], [2, 0, 0]])
    np.testing.assert_array_equal(f, [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
