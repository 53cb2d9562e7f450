"""Regenerate the README gallery: `python -m effects.gallery` writes, for every preset, a still
(frame 60, 384x288 PNG) and a small GIF (240x180, 75 frames) into effects/gallery/."""

from pathlib import Path

import effects
import fx
import render

FOLDER = Path(__file__).with_name("gallery")


def main() -> None:
    fx.init()
    FOLDER.mkdir(exist_ok=True)
    for name in effects.names():
        still, loop = effects.build(name, seed=0), effects.build(name, seed=0)
        render.still(still.scene, still.view, FOLDER / f"{name}.png", frame=60, size=(384, 288))
        render.animate(loop.scene, loop.view, 75, FOLDER / f"{name}.gif", size=(240, 180))
        print(f"{name}: {FOLDER / (name + '.png')}, {FOLDER / (name + '.gif')}")


if __name__ == "__main__":
    main()
