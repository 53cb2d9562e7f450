"""Lamps: fixed point lights seen as glowing points (street lamps in the rain).

An additive layer with no pool: each lamp at its position is splatted like a render.Points particle
(energy-normalised, a gaussian of sigma radius / 2, hidden behind the opaque layers' depth), so
the bloom gives it its halo. A render.Floor given the same positions lights the ground with them and
mirrors them when wet; this layer draws only the lamps themselves.
"""

import dataclasses

import numpy as np
import taichi as ti

from fx import validate
from fx.errors import ParameterError
from render.floor import MAX_LAMPS
from render.raster import camera_project


@dataclasses.dataclass(frozen=True)
class Lamps:
    """Glowing lamp heads (parameters). positions: ((x, y, z), ...) m, at most MAX_LAMPS. color:
    linear RGB. energy: light per lamp as render.Points counts it (a 512 px high frame). radius: m."""

    positions: tuple
    color: tuple = (1.0, 0.62, 0.3)
    energy: float = 4.0
    radius: float = 0.12
    group = "additive"  # not drawn again in a wet floor: the floor mirrors its lamps itself

    def __post_init__(self):
        try:
            rows = np.asarray(self.positions, dtype=float).reshape(-1, 3)
        except (TypeError, ValueError):
            raise ParameterError(f"positions={self.positions!r} is not allowed; give ((x, y, z), ...) in m") from None
        if len(rows) > MAX_LAMPS or not np.all(np.isfinite(rows)):
            raise ParameterError(f"positions={self.positions!r} is not allowed; give at most {MAX_LAMPS} finite ones")
        object.__setattr__(self, "positions", tuple(tuple(float(c) for c in row) for row in rows))
        object.__setattr__(self, "color", validate.rgb("color", self.color))
        validate.scalar("energy", self.energy, low=0.0)
        validate.scalar("radius", self.radius, low=0.0)

    def draw(self, raster, cam, scale: float, fps: float) -> None:
        # launched even with no lamps (one unread row), so a re-tune from none to some compiles nothing
        at = np.asarray(self.positions or ((0.0, 0.0, 0.0),), np.float32)
        light = np.asarray(self.color, np.float32) * np.float32(self.energy * scale)
        _glow(raster, at, len(self.positions), cam, light, self.radius, raster.depth_test)


@ti.kernel
def _glow(
    raster: ti.template(),
    at: ti.types.ndarray(),
    n: ti.i32,
    cam: ti.types.ndarray(),
    light: ti.types.ndarray(),
    radius: ti.f32,
    depth_test: ti.i32,
):
    e = ti.Vector([light[0], light[1], light[2]])
    for k in range(n):
        px, py, z, ppu = camera_project(cam, ti.Vector([at[k, 0], at[k, 1], at[k, 2]]))
        if z >= cam[16] and not (depth_test and raster.hidden(px, py, z)):
            raster.splat(raster.hdr, px, py, radius * ppu, e)
