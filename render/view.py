"""View: how a scene looks (parameters): its layers, camera and look. A scene simulates; a view of
it draws; `render.animate(scene, view, ...)` turns both into frames."""

import dataclasses
import functools

from fx.errors import ParameterError
from render.camera import Camera, CameraPath
from render.floor import Floor
from render.hair import Hair
from render.lamps import Lamps
from render.layers import LAYERS
from render.post import Look
from render.shaft import LightShaft
from render.skyline import Skyline

TRACED = (Hair, Floor, LightShaft)  # layers that trace each pixel's ray through a pinhole: perspective only


@dataclasses.dataclass(frozen=True)
class View:
    """layers: render.Points, Streaks, Strands, Quads, Sprites, Hair, Floor, LightShaft, Skyline or Lamps,
    drawn opaque first (after a backdrop), translucent composited over them, additive light on top
    (in the given order within each group).
    camera: a render.Camera or CameraPath. look: a render.Look (the default: a black background,
    ACES tone map)."""

    layers: tuple
    camera: object = Camera()
    look: Look = Look()

    def __post_init__(self):
        layers = tuple(self.layers)
        for k, layer in enumerate(layers):
            if not isinstance(layer, LAYERS + TRACED + (Skyline, Lamps)):
                raise ParameterError(
                    f"layers[{k}]={layer!r} is not allowed; use render.Points, Streaks, Strands, Quads, Sprites, "
                    "Hair, Floor, LightShaft, Skyline or Lamps"
                )
        if sum(layer.group == "backdrop" for layer in layers) > 1:
            raise ParameterError("a view holds at most one backdrop layer (render.Skyline)")
        object.__setattr__(self, "layers", layers)
        if not isinstance(self.camera, (Camera, CameraPath)):
            raise ParameterError(f"camera={self.camera!r} is not allowed; use render.Camera or render.CameraPath")
        if any(isinstance(layer, Hair) for layer in layers) and any(
            layer.group == "opaque" and not isinstance(layer, Hair) for layer in layers
        ):
            raise ParameterError(
                "render.Hair keeps no depth buffer, so it cannot share a view with render.Floor or render.Quads"
            )
        traced = [type(layer).__name__ for layer in layers if isinstance(layer, TRACED)]
        kinds = {c.kind for _, c in self.camera.keys} if isinstance(self.camera, CameraPath) else {self.camera.kind}
        if traced and "orthographic" in kinds:
            raise ParameterError(f"render.{traced[0]} traces rays through a pinhole; use a perspective camera")
        if not isinstance(self.look, Look):
            raise ParameterError(f"look={self.look!r} is not allowed; use render.Look")

    @functools.cached_property
    def preview(self) -> "View":
        """The view as a live preview draws it (`fx studio`): each layer that has a lighter draft
        (render.Hair: fewer children) replaced by it, the others as they are."""
        layers = tuple(layer.preview() if hasattr(layer, "preview") else layer for layer in self.layers)
        return dataclasses.replace(self, layers=layers)

    def groups(self):
        """The layers in drawing order: (group name, its layers) for backdrop (drawn onto the
        background, keeping no depth: render.Skyline), opaque, translucent, additive."""
        return [
            (group, [layer for layer in self.layers if layer.group == group])
            for group in ("backdrop", "opaque", "translucent", "additive")
        ]
