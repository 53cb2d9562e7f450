"""Frame writers: PNG (one file or a numbered sequence), GIF, MP4 and WebP, chosen by extension.

Every file is written to a temporary name in the destination folder and renamed into place, so an
interrupted render never leaves a broken file where a good one was; the temporary is removed on
any error. GIF frame delays are whole 1/100 s and WebP's whole ms, so the delays alternate to keep
time (see frame_delays); a GIF frame shows for at least 20 ms (browsers play shorter delays as
~100 ms), so above 50 fps some frames are left out. GIFs and WebPs loop forever.

- GIF: one palette for the whole animation (render.palette: a median cut of its colours; a frame
  of at most 256 colours keeps its own), the frames mapped to it, then render.gif writes each
  frame's changed box with its unchanged pixels transparent (Pillow's optimize, without its RGBA
  comparisons) and Pillow only LZW-codes them; identical neighbours merge, summing their time.
- PNG: zlib level 1 (lossless like any level; measured on the presets: about twice as fast as
  Pillow's default 6, files 8 to 28 % larger).
- MP4: libx264 at CRF 8 with the veryfast preset (measured on the presets: within 0.1 dB of the
  PSNR of CRF 10 at the medium preset, about twice as fast, files 10 to 30 % larger). Needs the
  `mp4` extra (imageio-ffmpeg, which ships its own ffmpeg).
- WebP: Pillow's, quality 85 at its default effort (method 4), through imageio.
"""

import contextlib
import math
from pathlib import Path

import numpy as np

from fx.errors import OutputError
from fx.files import atomic, check_folder, check_not_folder
from render.gc_pause import gc_paused

FORMATS = {".png": "png", ".gif": "gif", ".mp4": "mp4", ".webp": "webp"}


def output_format(path) -> str:
    """The format of an output path, or OutputError naming the allowed extensions."""
    suffix = Path(path).suffix.lower()
    name = Path(path).name
    if not suffix and name.startswith(".") and name.lower() in FORMATS:  # '.gif' is a hidden file's name, no extension
        raise OutputError(f"output {str(path)!r} has no name before its extension; give one, such as 'out{name}'")
    if suffix not in FORMATS:
        raise OutputError(
            f"output {str(path)!r} has an unknown extension {suffix or '(none)'!r}; use one of {', '.join(FORMATS)}"
        )
    return FORMATS[suffix]


def check_output(path, create_folder: bool = False, size=None) -> str:
    """Refuse, before any work, an output that cannot be written: unknown extension, a missing or
    read-only folder (create_folder: one that could be made is fine), MP4 without its extra or of
    an odd size (width, height). Returns the format."""
    check_not_folder(path, "out.gif")  # before the extension: a folder's name has none to speak of
    kind = output_format(path)
    check_folder(path, create=create_folder)
    if kind == "mp4" and size is not None and (size[0] % 2 or size[1] % 2):
        width, height = size
        raise OutputError(
            f"size {width}x{height} is not allowed for MP4, whose H.264 4:2:0 colour needs an even width and "
            f"height; use {width - width % 2}x{height - height % 2}, or .gif, .webp or .png"
        )
    if kind == "mp4":
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise OutputError(
                "MP4 output needs the mp4 extra: pip install 'fx[mp4]' (or use .gif, .webp, .png)"
            ) from None
    return kind


MIN_GIF_DELAY_MS = 20  # browsers play a shorter GIF delay as 100 ms


def frame_delays(count: int, fps: float, step_ms: int, shortest_ms: int = 0) -> tuple[list, list]:
    """Which of `count` frames to show and for how long, so that the animation keeps time when
    delays are whole multiples of step_ms: frame k starts at k/fps rounded to step_ms (within
    step_ms / 2), and delays alternate (30, 40, 30 ms at 30 fps in a GIF). A frame that would show
    for less than shortest_ms is left out (its time goes to the frame before). Returns (the frames
    kept, their delays in ms); the delays sum to count/fps rounded to step_ms."""
    starts = [step_ms * math.floor(1000.0 * k / fps / step_ms + 0.5) for k in range(count + 1)]
    kept = [0]
    for k in range(1, count):
        if starts[k] - starts[kept[-1]] >= shortest_ms:
            kept.append(k)
    if len(kept) > 1 and starts[count] - starts[kept[-1]] < shortest_ms:
        kept.pop()  # the last one would flash: the one before shows until the end
    ends = [starts[k] for k in kept[1:]] + [starts[count]]
    delays = [max(end - starts[k], shortest_ms, step_ms) for k, end in zip(kept, ends)]
    return kept, delays


def sequence_paths(path, count: int) -> list[Path]:
    """Where a PNG sequence of `count` frames goes: the path itself for one, stem_0000.png ... otherwise."""
    path = Path(path)
    if count == 1:
        return [path]
    return [path.with_name(f"{path.stem}_{k:04d}{path.suffix}") for k in range(count)]


PNG_LEVEL = 1  # zlib level
MP4_OPTIONS = ["-crf", "8", "-preset", "veryfast"]  # libx264


def write(path, frames, fps: float) -> list[Path]:
    """Write (n, H, W, 3) u8 frames to path in the format of its extension; returns the files written."""
    frames = np.asarray(frames, dtype=np.uint8)
    kind = check_output(path, size=(frames.shape[2], frames.shape[1]))
    path = Path(path)
    if kind == "png":
        return _write_pngs(path, frames)
    with atomic(path) as tmp:
        if kind == "gif":
            kept, delays = frame_delays(len(frames), fps, 10, MIN_GIF_DELAY_MS)  # GIF delays are in 1/100 s
            write_gif(tmp, _kept(frames, kept), delays)
        elif kind == "webp":
            write_webp(tmp, frames, fps)
        else:
            import imageio.v2 as iio2

            options = dict(codec="libx264", quality=None, ffmpeg_params=MP4_OPTIONS, macro_block_size=2)
            iio2.mimwrite(tmp, list(frames), fps=fps, format="FFMPEG", **options)
    return [path]


WEBP_QUALITY = 85


def write_webp(target, frames, fps: float, quality: int = WEBP_QUALITY, method: int = 4):
    """A looping animated WebP of u8 frames at fps (delays in whole ms that keep time); target: a path,
    or "<bytes>" to get the file's bytes back. method: Pillow's effort, 0 (fastest) to 6."""
    import imageio.v3 as iio

    kept, delays = frame_delays(len(frames), fps, 1)
    return iio.imwrite(
        target, _kept(frames, kept), extension=".webp", duration=delays, loop=0, quality=quality, method=method
    )


def _kept(frames, kept: list):
    """frames[kept], without copying every frame when all are kept (the usual case)."""
    return frames if len(kept) == len(frames) else frames[kept]


def write_png(path, frame) -> None:
    """One u8 RGB frame as a PNG at zlib level PNG_LEVEL."""
    from PIL import Image

    Image.fromarray(frame).save(path, format="PNG", compress_level=PNG_LEVEL)


def _write_pngs(path: Path, frames) -> list[Path]:
    written = sequence_paths(path, len(frames))
    # every frame goes to its temporary first; only when all are complete are they renamed,
    # so an interrupted sequence leaves the old one whole
    with contextlib.ExitStack() as stack:
        for frame, target in zip(frames, written):
            write_png(stack.enter_context(atomic(target)), frame)
    if len(frames) > 1:  # a longer earlier render of the same sequence must not leave stale frames
        for old in path.parent.glob(f"{path.stem}_[0-9][0-9][0-9][0-9]{path.suffix}"):
            if int(old.stem.rsplit("_", 1)[1]) >= len(frames):
                old.unlink()
    return written


def write_gif(path, frames, delays) -> None:
    """A looping GIF of u8 frames shown for delays ms each (multiples of 10): one palette for all of
    them (render.palette), each frame coded as it is mapped to it; identical neighbours merge,
    summing their delays (render.gif)."""
    from render import gif, palette

    with gc_paused(), open(path, "wb") as fp:
        shared, paletted = palette.paletted(frames)
        gif.write(fp, paletted, shared, list(delays))
