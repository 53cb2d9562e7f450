"""What the studio page asks for, checked before any work: one clear error naming the value and what is
allowed, as the command line gives it, with the parameter it is about.

A message is JSON: {"type": "preview" | "render" | "snapshot", "id": n, "preset": key, "values": {dotted
name: value}, "seed": n, "frames": n, "fps": x, "size": [w, h], "format": "gif", "frame": k}.
"""

import dataclasses
import functools

from fx import validate
from fx.errors import ParameterError
from fx.scene import MAX_FPS, MAX_FRAMES
from fx.studio import tree

KINDS = ("preview", "render", "snapshot")
FORMATS = ("gif", "mp4", "webp", "png")
MAX_MESSAGE_BYTES = 64 * 1024  # a whole parameter tree is a few kB
PREVIEW_SIZE = (320, 240)
MAX_PREVIEW_SIDE = 1280
MAX_RENDER_SIDE = 4096  # as `fx render --size`
MIN_SIDE = 16
MAX_ID = 2**31 - 1
MAX_PREVIEW_FRAMES = 900  # 30 s at 30 fps: a longer run previews its first 900 frames (the page keeps them all)


@dataclasses.dataclass(frozen=True)
class Request:
    """One checked request (parameters): its kind and id, the preset key and the Preset it was checked
    against (model), validated parameters, seed, frame count and rate, frame size, output format
    (render) and frame (snapshot)."""

    kind: str
    id: int
    preset: str
    model: object
    params: object
    seed: int
    frames: int
    fps: float
    size: tuple
    format: str = "gif"
    frame: int = 0

    @functools.cached_property
    def values(self) -> dict:
        from fx.params import as_flat_dict

        return as_flat_dict(self.params)


def _keyed(key: str, check, *args, **limits):
    """check(*args, **limits), its ParameterError naming `key` (the control it is shown beside)."""
    try:
        return check(*args, **limits)
    except ParameterError as error:
        raise ParameterError(str(error), key) from None


def _size(value, high: int) -> tuple:
    if not (isinstance(value, list | tuple) and len(value) == 2):
        shown = f" {value!r}" if isinstance(value, str) else f"={value!r}"  # the box's text, or what a script sent
        raise ParameterError(f"size{shown} is not allowed; use WIDTHxHEIGHT, e.g. 640x360", "size")
    sides = ("width", "height")
    try:
        return tuple(validate.integer(side, given, low=MIN_SIDE, high=high) for side, given in zip(sides, value))
    except ParameterError as error:  # the whole size, then what is wrong with the side
        shown = "x".join(map(str, value)) if all(type(v) is int for v in value) else repr(list(value))
        raise ParameterError(f"size {shown} is not allowed: {error}", "size") from None


def parse(message, presets: dict) -> Request:
    """A page's message as a Request, or ParameterError (its key names the field or parameter)."""
    if not isinstance(message, dict):
        raise ParameterError(f"a message must be a JSON object; got {type(message).__name__}")
    kind = message.get("type")
    if kind not in KINDS:
        raise ParameterError(f"type={kind!r} is not allowed; use one of {', '.join(KINDS)}", "type")
    request_id = _keyed("id", validate.integer, "id", message.get("id"), low=0, high=MAX_ID)
    key = message.get("preset")
    if not isinstance(key, str) or key not in presets:
        raise ParameterError(f"preset={key!r} is not allowed; use one of {', '.join(presets)}", "preset")
    preset = presets[key]
    values = message.get("values", {})
    if not isinstance(values, dict):
        raise ParameterError(f"values={values!r} is not allowed; use an object of dotted names", "values")
    try:
        params = preset.parameters(values)
    except ParameterError as error:
        raise ParameterError(str(error), tree.leaf_of(preset.params, error.key) or error.key) from None
    seed = _keyed("seed", validate.seed, "seed", message.get("seed", 0))
    fps = float(_keyed("fps", validate.scalar, "fps", message.get("fps", 30.0), low=1.0, high=MAX_FPS))
    frames = _keyed("frames", validate.integer, "frames", message.get("frames", preset.frames), low=1, high=MAX_FRAMES)
    if kind == "preview":
        frames = min(frames, MAX_PREVIEW_FRAMES)
    side = MAX_PREVIEW_SIDE if kind == "preview" else MAX_RENDER_SIDE
    size = _size(message.get("size", PREVIEW_SIZE), side)
    out_format = message.get("format", "gif")
    if out_format not in FORMATS:
        raise ParameterError(f"format={out_format!r} is not allowed; use one of {', '.join(FORMATS)}", "format")
    frame = _keyed("frame", validate.integer, "frame", message.get("frame", 0), low=0, high=MAX_FRAMES)
    return Request(kind, request_id, key, preset, params, seed, frames, fps, size, out_format, frame)
