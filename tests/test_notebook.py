"""Jupyter: an effect, and a finished render, show inline as an animated WebP in the HTML they return."""

import base64
import io
import re

import numpy as np
from PIL import Image

import effects
import fx
import render


def embedded(html: str) -> Image.Image:
    match = re.fullmatch(
        r'<img src="data:image/webp;base64,([A-Za-z0-9+/=]+)" width="(\d+)" height="(\d+)" alt="[^"]*">', html
    )
    assert match, html[:200]
    return Image.open(io.BytesIO(base64.b64decode(match.group(1))))


def frames_at(image: Image.Image, count: int, fps: float):
    """The picture the animation shows at the start of each of `count` frames (identical neighbours are
    stored once, with their times summed), and its whole length in ms."""
    stored = []
    for k in range(image.n_frames):
        image.seek(k)
        image.load()
        stored.append((image.info["timestamp"], image.info["duration"], np.asarray(image.convert("RGB"), np.int16)))
    shown = [next(p for start, _, p in reversed(stored) if start <= round(1000 * k / fps)) for k in range(count)]
    return shown, stored[-1][0] + stored[-1][1]


JUPYTER_HOOK = "_repr_html_"  # the method a notebook calls, by name, to show an object as HTML


def test_jupyter_shows_the_html():
    for kind in (fx.Effect, render.Animation):
        assert getattr(kind, JUPYTER_HOOK) is kind.html


def test_a_render_shows_inline_as_the_frames_it_holds():
    effect = effects.build("rain", {"drops.rate": 800.0}, seed=2)
    animation = effect.render(frames=15, size=(96, 72))
    assert animation.frames.shape == (15, 72, 96, 3) and animation.fps == 30.0
    image = embedded(animation.html())
    shown, shown_ms = frames_at(image, 15, 30.0)
    assert image.size == (96, 72) and shown_ms == 500  # 15 frames at 30 fps, delays that keep time
    for ours, theirs in zip(animation.frames, shown):
        assert np.abs(ours.astype(np.int16) - theirs).mean() < 2.5  # lossy WebP at quality 80 (a frame off: over 5)


def test_an_effect_shows_its_animation_from_frame_0_and_is_left_where_it_was():
    effect = effects.build("fireworks", {"burst.count": 80}, seed=1)
    for _ in range(5):
        effect.scene.advance()
    before = effect.scene.snapshot()
    image = embedded(effect.html())
    assert effect.scene.frame == 5 and fx.compare(effect.scene.snapshot(), before).equal
    shown, shown_ms = frames_at(image, 120, 30.0)
    assert image.size == (320, 240) and shown_ms == 4000  # the preset's 120 frames
    fresh = effects.build("fireworks", {"burst.count": 80}, seed=1).render(size=(320, 240))
    assert max(np.abs(a.astype(np.int16) - b).mean() for a, b in zip(fresh.frames, shown)) < 2.5
