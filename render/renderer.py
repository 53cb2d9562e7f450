"""Renderer: one frame of a scene as its view shows it (state: the frame buffers of one size)."""

import numpy as np

from fx import validate
from render.defocus import defocus
from render.post import Post
from render.raster import REFLECTION_SHRINK, Raster

REFERENCE_HEIGHT = 512  # layer energies are given for a frame this many pixels high
MAX_SIDE = 8192
NO_BACKDROP = np.zeros((1, 1, 3), np.float32)  # the clear's backdrop argument when a view has none (unread)


class Renderer:
    """Buffers and kernels for one frame size (state: the buffers). Every frame clears and refills
    all of them, so one renderer draws any number of scenes and views exactly as a fresh one."""

    def __init__(self, width: int, height: int):
        self.width = validate.integer("width", width, low=1, high=MAX_SIDE)
        self.height = validate.integer("height", height, low=1, high=MAX_SIDE)
        self.raster = Raster(width, height)
        self.post = Post(width, height)

    def render(self, scene, view, out: np.ndarray | None = None) -> np.ndarray:
        """Draw the scene's current state as the view shows it: an (H, W, 3) u8 frame, written into
        out when given (a C-contiguous array of that shape)."""
        raster, look = self.raster, view.look
        camera = view.camera.at(scene.time)
        cam = camera.packed(self.width, self.height)
        bottom = np.asarray(look.background_bottom, dtype=np.float32)
        top = np.asarray(look.background_top, dtype=np.float32)
        raster.background = np.concatenate([bottom, top])
        raster.camera_moves = view.camera.moves  # the traced layers re-trace every frame with kernels then
        groups = dict(view.groups())
        backdrop = None  # what a backdrop layer (render.Skyline) adds to the background, kept between frames
        for layer in groups["backdrop"]:
            backdrop = layer.backdrop(raster, cam)
        opaque = bool(groups["opaque"])
        raster.clear(raster.background, opaque, NO_BACKDROP if backdrop is None else backdrop, backdrop is not None)
        raster.depth_test = int(opaque)
        raster.floor_drawn = False
        scale = (self.height / REFERENCE_HEIGHT) ** 2
        for mirror in (layer for layer in groups["opaque"] if getattr(layer, "reflections", False)):
            # first the light of the additive layers as a wet floor shows it, through the mirrored
            # camera: the floor adds it as it shades, so what covers the floor covers it too
            with raster.reflecting(mirror.height):
                mirrored = camera.mirrored(self.width, self.height, mirror.height, REFLECTION_SHRINK)
                small = (self.height / REFLECTION_SHRINK / REFERENCE_HEIGHT) ** 2  # the energy scale there
                for layer in groups["additive"]:
                    if getattr(layer, "reflected", False):
                        layer.draw(raster, mirrored, small, scene.fps)
        for group, layers in view.groups():  # backdrop, opaque, translucent over them, additive light on top
            for layer in layers:
                layer.draw(raster, cam, scale, scene.fps)
            if group == "opaque" and layers and camera.blur_surfaces:
                defocus(raster, cam)  # the lens on what the opaque layers drew (the splats do their own)
            if group == "translucent" and layers:
                raster.composite_translucent()
        return self.post.finish(raster.hdr, look, out)


_RENDERERS: dict = {}  # (width, height) -> Renderer: its kernels compile once per size and process


def renderer_for(width: int, height: int) -> Renderer:
    """The process's renderer of this size, made on first use: a Renderer's kernels compile per
    instance, and every frame clears and refills its buffers, so one per size serves every scene."""
    key = (
        validate.integer("width", width, low=1, high=MAX_SIDE),
        validate.integer("height", height, low=1, high=MAX_SIDE),
    )
    if key not in _RENDERERS:
        _RENDERERS[key] = Renderer(*key)
    return _RENDERERS[key]
