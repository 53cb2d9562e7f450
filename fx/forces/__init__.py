"""Forces, one module per family; see fx.forces.base for the hooks they implement."""

from fx.forces.base import Force, PairForce, Rates
from fx.forces.constant import Constant, ConstantAcceleration, ConstantForce, Gravity
from fx.forces.drag import Drag, PlateDrag, Wind
from fx.forces.fields import Attractor, MovingSphere, PlaneWall, SpherePenalty
from fx.forces.flow import Advect, CurlNoise, FlowField, Vortex
from fx.forces.springs import Springs

__all__ = [
    "Advect",
    "Attractor",
    "Constant",
    "ConstantAcceleration",
    "ConstantForce",
    "CurlNoise",
    "Drag",
    "FlowField",
    "Force",
    "Gravity",
    "MovingSphere",
    "PairForce",
    "PlaneWall",
    "PlateDrag",
    "Rates",
    "SpherePenalty",
    "Springs",
    "Vortex",
    "Wind",
]
