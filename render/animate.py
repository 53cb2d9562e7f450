"""Turning a scene and its view into frames and files: animate, still.

The output is checked before any simulation runs (extension, folder, MP4 extra), frames are kept
in memory (120 frames of 512x512 are 94 MB) and written atomically at the end. A progress bar
shows on a terminal and stays quiet when stderr is piped or CI is set.
"""

import base64
import dataclasses
import os
import time

import numpy as np

from fx import memory, validate
from fx.errors import ParameterError
from fx.progress import bar as progress_bar
from fx.scene import DEFAULT_SIZE, MAX_FPS, MAX_FRAMES
from render import writers
from render.gc_pause import gc_paused
from render.renderer import renderer_for
from render.view import View


def check_memory(frames: int, size) -> None:
    """CapacityError up front when the frames animate() keeps for encoding would not fit in
    memory: frames x width x height x 3 bytes, plus the renderer's float buffers."""
    width, height = size
    frame_bytes = frames * width * height * 3
    buffers = width * height * 4 * 3 * 4  # HDR image, bloom levels and scratch, float32 RGB
    memory.check(frame_bytes + buffers, f"{frames} frames of {width}x{height}", "render fewer frames or a smaller size")


def _check_view(view) -> None:
    if not isinstance(view, View):
        raise ParameterError(f"view={view!r} is not allowed; use a render.View (an effect's is effect.view)")


def render_frames(scene, view, frames: int, size=DEFAULT_SIZE, label: str = "rendering", on_frame=None) -> tuple:
    """Simulate and render `frames` frames of the scene as the view shows it: ((frames, H, W, 3)
    u8 images, {"simulate", "render"} seconds). A progress bar shows on a terminal; on_frame(done)
    is called after each frame (the studio's progress)."""
    _check_view(view)
    frames = validate.integer("frames", frames, low=1, high=MAX_FRAMES)
    check_memory(frames, size)
    renderer = renderer_for(*size)
    timings = {"simulate": 0.0, "render": 0.0}
    images = memory.small_pages((frames, renderer.height, renderer.width, 3), np.uint8)
    progress = progress_bar(frames, label)
    try:
        with gc_paused():
            for k in range(frames):
                start = time.perf_counter()
                scene.advance()
                middle = time.perf_counter()
                renderer.render(scene, view, images[k])  # straight into the animation's frames
                timings["simulate"] += middle - start
                timings["render"] += time.perf_counter() - middle
                if progress is not None:
                    progress.advance(progress.task_ids[0])
                if on_frame is not None:
                    on_frame(k + 1)
    finally:
        if progress is not None:
            progress.stop()
    return images, timings


def animate(scene, view, frames: int, out, size=DEFAULT_SIZE, fps=None) -> dict:
    """Simulate and render `frames` frames of the scene, as the view shows it, into `out` (.gif,
    .mp4, .webp, or .png frames).

    Returns timings in seconds: {"simulate", "render", "encode", "files"}. fps defaults to the
    scene's (the simulation's step is fixed at build time, so a different fps is refused).
    """
    fps = scene.fps if fps is None else validate.scalar("fps", fps, low=1.0, high=MAX_FPS)
    if abs(fps - scene.fps) > 1e-9:
        raise ParameterError(f"fps={fps:g} differs from the scene's {scene.fps:g}; build the scene at that fps")
    writers.check_output(out, size=size)
    images, timings = render_frames(scene, view, frames, size, f"rendering {os.path.basename(str(out))}")
    start = time.perf_counter()
    timings["files"] = writers.write(out, images, fps)
    timings["encode"] = time.perf_counter() - start
    return timings


def still(scene, view, out, frame: int = 0, size=DEFAULT_SIZE) -> np.ndarray:
    """Advance the scene `frame` frames, render one PNG of it, as the view shows it, to out and return it."""
    _check_view(view)
    if writers.output_format(out) != "png":
        raise ParameterError(f"still() writes PNG; {str(out)!r} is not a .png path")
    writers.check_output(out)
    for _ in range(validate.integer("frame", frame, low=0, high=MAX_FRAMES)):
        scene.advance()
    image = renderer_for(*size).render(scene, view)
    writers.write(out, image[None], scene.fps)
    return image


NOTEBOOK_SIZE = (320, 240)
NOTEBOOK_QUALITY = 80  # WebP; at Pillow's fastest effort (method 0) 120 frames of 320x240 encode in ~0.6 s


@dataclasses.dataclass(frozen=True)
class Animation:
    """Rendered frames (a record): (n, H, W, 3) u8 images and their rate. In Jupyter it shows inline as
    a looping animated WebP; save() writes it like `fx render` does."""

    frames: np.ndarray
    fps: float

    def save(self, path) -> list:
        """Write the frames to path (.gif, .mp4, .webp, .png) atomically; returns the files written."""
        return writers.write(path, self.frames, self.fps)

    def html(self) -> str:
        """An <img> of the frames as an embedded, looping animated WebP."""
        data = writers.write_webp("<bytes>", self.frames, self.fps, quality=NOTEBOOK_QUALITY, method=0)
        height, width = self.frames.shape[1:3]
        seconds = len(self.frames) / self.fps
        return (
            f'<img src="data:image/webp;base64,{base64.b64encode(data).decode()}" width="{width}" '
            f'height="{height}" alt="{len(self.frames)} frames, {seconds:.3g} s at {self.fps:g} fps">'
        )

    _repr_html_ = html  # what Jupyter shows
