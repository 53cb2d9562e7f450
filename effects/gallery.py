"""Regenerate the README gallery: `python -m effects.gallery` writes, for every preset, a 16:9
still (frame STILL_FRAME, 640x360 PNG) and a small GIF (320x180, 75 frames) into effects/gallery/,
hair's groom at 640x480 (frame 40), and a screenshot of `fx studio` (when Debian's Chromium and
Playwright are installed, as the test extras do)."""

import tempfile
from pathlib import Path

import effects
import fx
import render

FOLDER = Path(__file__).with_name("gallery")
STILL_SIZE, LOOP_SIZE = (640, 360), (320, 180)
STILL_FRAME = {"confetti": 45, "hair": 60}  # confetti mid-flight, with flakes landed; the others at frame 60


def main() -> None:
    fx.init()
    FOLDER.mkdir(exist_ok=True)
    for name in effects.names():
        still, loop = effects.build(name, seed=0), effects.build(name, seed=0)
        frame = STILL_FRAME.get(name, 60)
        render.still(still.scene, still.view, FOLDER / f"{name}.png", frame=frame, size=STILL_SIZE)
        render.animate(loop.scene, loop.view, 75, FOLDER / f"{name}.gif", size=LOOP_SIZE)
        print(f"{name}: {FOLDER / (name + '.png')}, {FOLDER / (name + '.gif')}")
    groom = effects.build("hair", seed=0)  # the README's Hair section: the groom larger, as it turns
    render.still(groom.scene, groom.view, FOLDER / "hair-groom.png", frame=40, size=(640, 480))
    studio_screenshot(FOLDER / "studio.png")


STUDIO_QUERY = "preset=fireworks&seed=3&burst.count=420&burst.palette=gold&spark.life=2.2"


def studio_screenshot(path: Path, frame: int = 75) -> None:
    """The studio page with a tweaked fireworks, paused at `frame`, as a PNG (skipped without Chromium)."""
    from fx.bench.studio import CHROMIUM, CHROMIUM_ARGS, DONE

    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        print("studio screenshot skipped: no Playwright (pip install -e '.[test]')")
        return
    if not Path(CHROMIUM).exists():
        print(f"studio screenshot skipped: no Chromium at {CHROMIUM}")
        return
    from fx.studio.process import start

    with tempfile.TemporaryDirectory() as folder, sync_playwright() as driver:
        studio = start(Path(folder), "fireworks")
        browser = driver.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1280, "height": 820})
            page.goto(f"{studio.base}/?{STUDIO_QUERY}")
            page.wait_for_function(DONE, arg=0, timeout=300_000)
            page.locator("#play").click()
            page.locator("#scrubber").fill(str(frame))
            page.screenshot(path=str(path))
        finally:
            browser.close()
            studio.stop()
    print(f"studio: {path}")


if __name__ == "__main__":
    main()
