"""fx: a headless, data-oriented particle-effects simulator in Taichi.

Importing fx does nothing observable: no ti.init, no fields, no printing. Call fx.init() once per
process (or let the first Particles start the defaults).
"""

import os

import fx.quick_exit  # noqa: F401 - before Taichi: its atexit handler must run after Taichi's

# Taichi prints a version banner on import; fx keeps stdout for the user's own output.
os.environ.setdefault("ENABLE_TAICHI_HEADER_PRINT", "False")

from fx.compare import Comparison, compare  # noqa: E402
from fx.emitters import Birth, Burst, Emitter, Flight, Shape, Velocity  # noqa: E402
from fx.errors import (  # noqa: E402
    CapacityError,
    FxError,
    NumericalError,
    OutputError,
    ParameterError,
    RuntimeConfigError,
    StabilityError,
)
from fx.forces import (  # noqa: E402
    Advect,
    Attractor,
    Constant,
    CurlNoise,
    Drag,
    Gravity,
    MovingSphere,
    PlaneWall,
    PlateDrag,
    Rates,
    SpherePenalty,
    Springs,
    Vortex,
    Wind,
)
from fx.integrators import RK4, XPBD, Euler, Exponential, Midpoint, SymplecticEuler  # noqa: E402
from fx.looks import BeamLight, LifeLook  # noqa: E402
from fx.preset import Accuracy, BenchSample, Effect, Preset, Regression  # noqa: E402
from fx.rigid import AngularDrag, ConstantTorque, Rotation, SpinDampingBelow, thin_plate  # noqa: E402
from fx.runtime import init  # noqa: E402
from fx.scene import Scene  # noqa: E402
from fx.simulation import Simulation  # noqa: E402
from fx.snapshot import Snapshot, load, save  # noqa: E402
from fx.state import Particles  # noqa: E402
from fx.strands import FollowTheLeader, strand_simulation  # noqa: E402
from fx.triggers import OnCollision, OnDeath, Trail  # noqa: E402
from fx.version import __version__  # noqa: E402, F401  (fx.__version__)

__all__ = [
    "Advect",
    "AngularDrag",
    "Attractor",
    "ConstantTorque",
    "Exponential",
    "Midpoint",
    "MovingSphere",
    "RK4",
    "Rotation",
    "XPBD",
    "thin_plate",
    "CapacityError",
    "Constant",
    "CurlNoise",
    "Drag",
    "Euler",
    "FollowTheLeader",
    "strand_simulation",
    "FxError",
    "Gravity",
    "NumericalError",
    "OutputError",
    "ParameterError",
    "Particles",
    "PlaneWall",
    "PlateDrag",
    "Rates",
    "RuntimeConfigError",
    "Simulation",
    "SpherePenalty",
    "SpinDampingBelow",
    "Springs",
    "StabilityError",
    "SymplecticEuler",
    "Vortex",
    "Wind",
    "init",
    "Snapshot",
    "Comparison",
    "save",
    "load",
    "compare",
    "Accuracy",
    "BeamLight",
    "BenchSample",
    "Birth",
    "Burst",
    "Effect",
    "Emitter",
    "Flight",
    "LifeLook",
    "OnCollision",
    "OnDeath",
    "Preset",
    "Regression",
    "Scene",
    "Shape",
    "Trail",
    "Velocity",
]
