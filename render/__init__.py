"""The software rasterizer: camera, primitives, HDR post and frame writers, off-screen.

    import render
    scene = render.Scene([sim], [render.Layer(pool, "streaks", color=(1, 0.6, 0.2))], render.Camera())
    render.animate(scene, frames=120, out="out/sparks.gif")
"""

import fx  # noqa: F401  (keeps Taichi's import banner off, as everywhere in fx)
from render.animate import Renderer, animate, still  # noqa: E402
from render.camera import Camera, CameraPath  # noqa: E402
from render.post import Look  # noqa: E402
from render.scene import Layer, Scene  # noqa: E402

__all__ = ["Camera", "CameraPath", "Layer", "Look", "Renderer", "Scene", "animate", "still"]
