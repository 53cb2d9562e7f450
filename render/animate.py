"""Turning a scene into frames and files: Renderer, render_frame, animate, still.

The output is checked before any simulation runs (extension, folder, MP4 extra), frames are kept
in memory (120 frames of 512x512 are 94 MB) and written atomically at the end. A progress bar
shows on a terminal and stays quiet when stderr is piped or CI is set.
"""

import os
import sys
import time

import numpy as np

from fx import memory, validate
from fx.errors import ParameterError
from render import writers
from render.raster import Raster
from render.post import Post

REFERENCE_HEIGHT = 512  # layer energies are given for a frame this many pixels high


class Renderer:
    """Buffers and kernels for one frame size (state: the buffers)."""

    def __init__(self, width: int, height: int):
        self.width = validate.integer("width", width, low=1, high=8192)
        self.height = validate.integer("height", height, low=1, high=8192)
        self.raster = Raster(width, height)
        self.post = Post(width, height)

    def render(self, scene) -> np.ndarray:
        """Draw the scene's current state: an (H, W, 3) u8 frame."""
        raster, look = self.raster, scene.look
        camera = scene.camera.at(scene.time)
        cam = camera.packed(self.width, self.height)
        bottom, top = (np.asarray(c, dtype=np.float32) for c in look.background)
        kinds = {layer.kind for layer in scene.layers}
        raster.clear(bottom, top, "quads" in kinds, "translucent" in kinds)
        scale = (self.height / REFERENCE_HEIGHT) ** 2
        # opaque first, translucent composited over it, additive light on top
        for group in (("quads",), ("translucent",), ("points", "streaks", "strands")):
            for layer in scene.layers:
                if layer.kind in group:
                    self._draw(layer, cam, scale, scene.fps)
            if group == ("translucent",) and "translucent" in kinds:
                raster.composite_translucent()
        return self.post.finish(raster.hdr, look)

    def _draw(self, layer, cam, scale, fps):
        p, raster = layer.particles, self.raster
        color = np.asarray((1.0, 1.0, 1.0) if layer.color == "column" else layer.color, dtype=np.float32)
        size = 0.0 if layer.size == "column" else layer.size
        use_color, use_size = layer.color == "column", layer.size == "column"
        if layer.kind in ("points", "streaks"):
            raster.points(p, cam, color, layer.energy * scale, size, layer.shutter / fps, use_color, use_size,
                          layer.kind == "streaks", layer.filter == "nearest", layer.falloff)
        elif layer.kind == "strands":
            raster.strands(p, cam, np.asarray(layer.root, np.float32), np.asarray(layer.tip, np.float32),
                           layer.energy, layer.width, layer.nodes, p.capacity // layer.nodes)
        elif layer.kind == "quads":
            light = np.asarray(layer.light, dtype=np.float64)
            raster.quads_visibility(p, cam, layer.half_size[0], layer.half_size[1])
            raster.quads_resolve(p, cam, (light / np.linalg.norm(light)).astype(np.float32), layer.energy,
                                 layer.ambient)
        else:
            raster.translucent(p, cam, color, layer.alpha, size, use_color, use_size)


def _progress(total: int, label: str):
    """A rich progress bar on a terminal; None when piped or under CI."""
    if not sys.stderr.isatty() or os.environ.get("CI"):
        return None
    from rich.progress import BarColumn, Progress, TimeRemainingColumn

    progress = Progress("[progress.description]{task.description}", BarColumn(), "{task.completed}/{task.total}",
                        TimeRemainingColumn(), transient=True)
    progress.start()
    progress.add_task(label, total=total)
    return progress


def check_memory(frames: int, size) -> None:
    """CapacityError up front when the frames animate() keeps for encoding would not fit in
    memory: frames x width x height x 3 bytes, plus the renderer's float buffers."""
    width, height = size
    frame_bytes = frames * width * height * 3
    buffers = width * height * 4 * 3 * 4  # HDR image, bloom levels and scratch, float32 RGB
    memory.check(frame_bytes + buffers, f"{frames} frames of {width}x{height}", "render fewer frames or a smaller size")


def animate(scene, frames: int, out, size=(512, 512), fps=None) -> dict:
    """Simulate and render `frames` frames of scene into `out` (.gif, .mp4, .webp, or .png frames).

    Returns timings in seconds: {"simulate", "render", "encode", "files"}. fps defaults to the
    scene's (the simulation's step is fixed at build time, so a different fps is refused).
    """
    frames = validate.integer("frames", frames, low=1, high=100_000)
    fps = scene.fps if fps is None else validate.scalar("fps", fps, low=1.0, high=240.0)
    if abs(fps - scene.fps) > 1e-9:
        raise ParameterError(f"fps={fps:g} differs from the scene's {scene.fps:g}; build the scene at that fps")
    writers.check_output(out)
    check_memory(frames, size)
    width, height = size
    renderer = Renderer(width, height)
    timings = {"simulate": 0.0, "render": 0.0, "encode": 0.0}
    images = np.empty((frames, renderer.height, renderer.width, 3), dtype=np.uint8)
    progress = _progress(frames, f"rendering {os.path.basename(str(out))}")
    try:
        for k in range(frames):
            start = time.perf_counter()
            scene.advance()
            middle = time.perf_counter()
            images[k] = renderer.render(scene)
            timings["simulate"] += middle - start
            timings["render"] += time.perf_counter() - middle
            if progress is not None:
                progress.advance(progress.task_ids[0])
    finally:
        if progress is not None:
            progress.stop()
    start = time.perf_counter()
    timings["files"] = writers.write(out, images, fps)
    timings["encode"] = time.perf_counter() - start
    return timings


def still(scene, out, frame: int = 0, size=(512, 512)) -> np.ndarray:
    """Advance the scene `frame` frames, render one PNG to out and return it."""
    if writers.output_format(out) != "png":
        raise ParameterError(f"still() writes PNG; {str(out)!r} is not a .png path")
    writers.check_output(out)
    for _ in range(validate.integer("frame", frame, low=0)):
        scene.advance()
    image = Renderer(*size).render(scene)
    writers.write(out, image[None], scene.fps)
    return image
