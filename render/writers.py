"""Frame writers: PNG (one file or a numbered sequence), GIF, MP4 and WebP, chosen by extension.

Every file is written to a temporary name in the destination folder and renamed into place, so an
interrupted render never leaves a broken file where a good one was; the temporary is removed on
any error. GIF frame delays are stored in 1/100 s (Pillow truncates), so the delay is rounded to
a multiple of 10 ms, at least 20 ms (browsers play shorter delays as ~100 ms); GIFs loop forever.
MP4 needs the `mp4` extra (imageio-ffmpeg, which ships its own ffmpeg).
"""

import contextlib
from pathlib import Path

import numpy as np

from fx.errors import OutputError
from fx.files import atomic, check_folder

FORMATS = {".png": "png", ".gif": "gif", ".mp4": "mp4", ".webp": "webp"}


def output_format(path) -> str:
    """The format of an output path, or OutputError naming the allowed extensions."""
    suffix = Path(path).suffix.lower()
    if suffix not in FORMATS:
        raise OutputError(f"output {str(path)!r} has an unknown extension {suffix or '(none)'!r}; "
                          f"use one of {', '.join(FORMATS)}")
    return FORMATS[suffix]


def check_output(path) -> str:
    """Refuse, before any work, an output that cannot be written: unknown extension, a missing or
    read-only folder, MP4 without its extra. Returns the format."""
    kind = output_format(path)
    check_folder(path, "out.gif")
    if kind == "mp4":
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise OutputError("MP4 output needs the mp4 extra: pip install 'fx[mp4]' (or use .gif, .webp, .png)") from None
    return kind


def gif_delay_ms(fps: float) -> int:
    """The GIF frame delay for fps: a multiple of 10 ms, at least 20 ms."""
    return max(20, int(round(1000.0 / fps / 10.0)) * 10)


def sequence_paths(path, count: int) -> list[Path]:
    """Where a PNG sequence of `count` frames goes: the path itself for one, stem_0000.png ... otherwise."""
    path = Path(path)
    if count == 1:
        return [path]
    return [path.with_name(f"{path.stem}_{k:04d}{path.suffix}") for k in range(count)]


def write(path, frames, fps: float) -> list[Path]:
    """Write (n, H, W, 3) u8 frames to path in the format of its extension; returns the files written."""
    import imageio.v3 as iio

    kind = check_output(path)
    frames = np.asarray(frames, dtype=np.uint8)
    path = Path(path)
    if kind == "png":
        written = sequence_paths(path, len(frames))
        # every frame goes to its temporary first; only when all are complete are they renamed,
        # so an interrupted sequence leaves the old one whole
        with contextlib.ExitStack() as stack:
            for frame, target in zip(frames, written):
                iio.imwrite(stack.enter_context(atomic(target)), frame)
        if len(frames) > 1:  # a longer earlier render of the same sequence must not leave stale frames
            for old in path.parent.glob(f"{path.stem}_[0-9][0-9][0-9][0-9]{path.suffix}"):
                if int(old.stem.rsplit("_", 1)[1]) >= len(frames):
                    old.unlink()
        return written
    with atomic(path) as tmp:
        if kind == "gif":
            iio.imwrite(tmp, frames, duration=gif_delay_ms(fps), loop=0)
        elif kind == "webp":
            iio.imwrite(tmp, frames, duration=int(round(1000.0 / fps)), loop=0, quality=85)
        else:
            import imageio.v2 as iio2

            iio2.mimwrite(tmp, list(frames), fps=fps, codec="libx264", quality=8, macro_block_size=2, format="FFMPEG")
    return [path]
