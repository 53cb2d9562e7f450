"""The software rasterizer: layers, camera, look and frame writers, off-screen.

import fx, render
view = render.View([render.Streaks(pool, color=(1, 0.6, 0.2))], render.Camera())
render.animate(scene, view, frames=120, out="out/sparks.gif")   # scene: an fx.Scene
"""

import fx  # noqa: F401  (keeps Taichi's import banner off, as everywhere in fx)
from render.animate import Animation, animate, still  # noqa: E402
from render.camera import Camera, CameraPath  # noqa: E402
from render.floor import Floor  # noqa: E402
from render.hair import Groom, Hair  # noqa: E402
from render.lamps import Lamps  # noqa: E402
from render.layers import Points, Quads, Sprites, Strands, Streaks  # noqa: E402
from render.post import Look  # noqa: E402
from render.raster import PER_PARTICLE  # noqa: E402
from render.renderer import Renderer, renderer_for  # noqa: E402
from render.shaft import LightShaft  # noqa: E402
from render.skyline import Skyline  # noqa: E402
from render.view import View  # noqa: E402

__all__ = [
    "Animation",
    "Camera",
    "CameraPath",
    "Floor",
    "Groom",
    "Hair",
    "Lamps",
    "LightShaft",
    "Look",
    "PER_PARTICLE",
    "Points",
    "Quads",
    "Renderer",
    "Skyline",
    "Sprites",
    "Strands",
    "Streaks",
    "View",
    "animate",
    "renderer_for",
    "still",
]
