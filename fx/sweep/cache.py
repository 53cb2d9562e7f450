"""The sweep cache: one entry per rendered variant, keyed by everything that decides its pixels.

key = sha256 of canonical JSON {preset, every validated parameter (flat, dotted names), seed, what
was rendered ("still" at frame K, or "animation" of N frames), size, fps, fx version + a digest of
the fx/effects/render sources, and for your own effect its file's path and a digest of its source}.
The digests mean an edited checkout or effect file never serves images made by older code, even
when the version number has not moved.

An entry is `<key>.png` (the cell shown on the PNG sheet), `<key>.npz` (every frame, lossless, for
animations; a GIF would quantise the colours before the sheet is assembled) and `<key>.json`
(what it is: the key's inputs, the render time, where it ran). Each file is written to a temporary
name and renamed into place, the JSON last: an entry without its JSON is not there.
"""

import functools
import hashlib
import io
import json
from pathlib import Path

import numpy as np

from fx.files import atomic

PACKAGES = ("fx", "effects", "render")


@functools.lru_cache(maxsize=1)
def code_version() -> str:
    """fx's version and a digest of the sources of its three packages, e.g. '0.1.0+3f2a9c81d0e4'."""
    import fx

    digest = hashlib.sha256()
    root = Path(fx.__file__).resolve().parent.parent
    for package in PACKAGES:
        for path in sorted((root / package).rglob("*.py")):
            digest.update(str(path.relative_to(root)).encode())
            digest.update(path.read_bytes())
    return f"{fx.__version__}+{digest.hexdigest()[:12]}"


def effect_version(preset) -> str:
    """What decides a preset's code: fx's own sources, plus its effect file's for one of your own."""
    if preset.source is None:
        return code_version()
    return f"{code_version()}+{hashlib.sha256(Path(preset.source).read_bytes()).hexdigest()[:12]}"


def key(preset, parameters: dict, seed: int, mode: str, frames: int, size, fps: float) -> tuple[str, dict]:
    """The cache key of a variant of a Preset and the inputs it hashes (mode "still": frames is the
    frame shown; mode "animation": frames is the animation's length)."""
    inputs = {
        "preset": preset.name,
        "parameters": parameters,
        "seed": seed,
        "mode": mode,
        "frames": frames,
        "size": list(size),
        "fps": fps,
        "version": effect_version(preset),
    }
    if preset.source is not None:
        inputs["source"] = preset.source
    text = json.dumps(inputs, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:32], inputs


def _write_atomic(path: Path, data: bytes) -> None:
    with atomic(path) as tmp:
        tmp.write_bytes(data)


class Cache:
    """A folder of rendered variants (state: the files). `Cache(None)` caches nothing."""

    def __init__(self, folder):
        self.folder = None if folder is None else Path(folder)

    def paths(self, key: str) -> dict:
        return {ext: self.folder / f"{key}.{ext}" for ext in ("json", "png", "npz")}

    def get(self, key: str, animated: bool):
        """The cached (n, H, W, 3) u8 frames of a variant, or None (absent, unreadable or incomplete)."""
        if self.folder is None:
            return None
        paths = self.paths(key)
        try:
            json.loads(paths["json"].read_text())
            if animated:
                with np.load(paths["npz"]) as data:
                    return data["frames"]
            import imageio.v3 as iio

            return iio.imread(paths["png"])[None]
        except (OSError, ValueError, KeyError):
            return None

    def put(self, key: str, frames: np.ndarray, shown: int, animated: bool, meta: dict) -> None:
        """Store a variant: the PNG of frame `shown`, all frames of an animation, the JSON last."""
        if self.folder is None:
            return
        from render import writers

        self.folder.mkdir(parents=True, exist_ok=True)
        paths = self.paths(key)
        writers.write(paths["png"], frames[shown][None], 30.0)
        if animated:
            buffer = io.BytesIO()
            np.savez_compressed(buffer, frames=frames)
            _write_atomic(paths["npz"], buffer.getvalue())
        _write_atomic(paths["json"], json.dumps(meta, sort_keys=True, indent=1).encode())
