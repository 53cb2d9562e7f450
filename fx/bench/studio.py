"""`fx bench studio`: the studio's speed as its page sees it, in headless Chromium (Debian's `chromium`,
driven by Playwright, both in the test extras): `fx studio` runs in a subprocess, and per preset the
page is opened and a parameter changed `--repeats` times, alternating two values.

Timed by the page itself (performance.now, from sending the change): the first preview frame's
arrival and the whole loop's (the preset's frames at 320x240), after a value change and after a
layout change (a pool capacity or node count: the pools are made again, and the page says so), and
for a preset that pre-rolls, after changes that keep its pre-rolled frame 0 (its view, and motion
that starts at frame 0; the server says so); and the first frame of a change made while the one
before it is still streaming (as in a drag: the older render has to stop first).
Medians are printed. Targets: the first frame within FIRST_FRAME_TARGET_S and the whole 4 s loop
within LOOP_TARGET_S, in a warm process.
"""

import shutil
import statistics
import tempfile
from pathlib import Path

from fx.errors import OutputError

FIRST_FRAME_TARGET_S = 0.3
LOOP_TARGET_S = 1.5
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"  # Debian's package
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
VALUE_CHANGES = {  # per preset, a value parameter and the factor its second value is of its default
    "confetti": ("flake.spin", 1.5),
    "dust": ("beam.brightness", 2.0),
    "fireworks": ("look.exposure", 1.5),
    "hair": ("strands.velocity_correction", 0.9),  # a strand's value: the pre-roll simulated again
    "rain": ("look.exposure", 1.5),
}
KEPT_CHANGES = {  # changes of a preset that pre-rolls that keep its frame 0, and what the server says of them
    "hair": (
        ("look.specular", 2.0, "only the view changed"),  # drawing only: the scene itself kept
        ("head.sway", 1.5, "the pre-roll does not read these"),  # motion from frame 0 on: frame 0 kept
    ),
}
DONE = """(after) => {
  const s = window.fxStudio;
  return s.doneId === s.previewId && s.previewId > after;
}"""


def add_arguments(parser, count, preset_names) -> None:
    parser.add_argument("--presets", type=preset_names, default=sorted(VALUE_CHANGES), help="comma-separated presets")
    parser.add_argument("--repeats", type=count, default=5, help="changes of each kind per preset (default 5)")


def _change(page, name: str, value) -> dict:
    """Type a value into a control, wait for its preview to finish: the page's timings of it (s)."""
    before = page.evaluate("window.fxStudio.previewId")
    page.evaluate("document.getElementById('notice').textContent = ''")  # what this change says, alone
    box = page.locator(f'.row[data-name="{name}"] input.value')
    box.fill(str(value))
    box.press("Tab")
    page.wait_for_function(DONE, arg=before, timeout=300_000)
    timing = page.evaluate("window.fxStudio.timings.find(t => t.id === window.fxStudio.previewId)")
    said = page.locator("#notice").text_content() or ""  # read even when hidden again (it shows for 4 s)
    return {
        "first": (timing["firstFrame"] - timing["sent"]) / 1000,
        "loop": (timing["done"] - timing["sent"]) / 1000,
        "said": said,
        "status": timing.get("summary") or "",  # what the server said the re-tune did
    }


STREAMING = """(args) => {
  // the newest preview has sent this many frames of its own: its re-tune is told ("tuned" drops the
  // frames of the one before), and they came after it
  const [after, frames] = args, s = window.fxStudio;
  const t = s.timings.find((t) => t.id === s.previewId);
  return s.previewId > after && t && t.summary !== undefined && s.jpegs.filter((j) => j).length >= frames;
}"""
STREAMED_FRAMES = 10  # the frames of one change that arrive before the next change comes, as in a drag


def _change_while_streaming(page, name: str, first_value, second_value) -> float:
    """Change a value, and change it again once STREAMED_FRAMES of its preview have arrived (as a drag
    does): the second change's first frame, in s from sending it (the first one's render stopped)."""
    before = page.evaluate("window.fxStudio.previewId")
    box = page.locator(f'.row[data-name="{name}"] input.value')
    box.fill(str(first_value))
    box.press("Tab")
    page.wait_for_function(STREAMING, arg=[before, STREAMED_FRAMES], timeout=300_000)
    streaming = page.evaluate("window.fxStudio.previewId")
    box.fill(str(second_value))
    box.press("Tab")
    page.wait_for_function(DONE, arg=streaming, timeout=300_000)
    timing = page.evaluate("window.fxStudio.timings.find(t => t.id === window.fxStudio.previewId)")
    return (timing["firstFrame"] - timing["sent"]) / 1000


def _layout_parameter(info: dict):
    """The first integer layout parameter of a preset and a second value for it."""
    for section in info["sections"]:
        for control in section["controls"]:
            if control["layout"] and control["kind"] == "int":
                low, high, default = control["min"], control["max"], control["default"]
                return control["name"], default + 1 if default < high else max(low, default - 1)
    return None, None


def measure(page, base: str, preset: str, repeats: int) -> dict:
    """One preset's medians: value and layout changes' first frame and loop, in s, and what the page said."""
    page.goto(f"{base}/?preset={preset}")
    page.wait_for_function(DONE, arg=0, timeout=300_000)
    info = page.evaluate(f"window.fxStudio.presets[{preset!r}]")
    controls = {c["name"]: c for section in info["sections"] for c in section["controls"]}

    def alternating(name: str, factor: float) -> list:
        """`repeats` changes of a parameter, between factor times its default and its default."""
        default = controls[name]["default"]
        return [_change(page, name, round(default * (factor if k % 2 == 0 else 1.0), 6)) for k in range(repeats)]

    name, factor = VALUE_CHANGES[preset]
    values = alternating(name, factor)
    default = controls[name]["default"]
    pairs = [(round(default * (1.0 + 0.1 * (k + 1) * (factor - 1.0)), 6), default) for k in range(repeats)]
    streaming = statistics.median(_change_while_streaming(page, name, *pair) for pair in pairs)
    kept = []
    for kept_name, factor, says in KEPT_CHANGES.get(preset, ()):
        changes = alternating(kept_name, factor)
        first, loop = (statistics.median(v[part] for v in changes) for part in ("first", "loop"))
        kept.append((kept_name, first, loop, all(says in v["status"] for v in changes)))
    layout_name, other = _layout_parameter(info)
    layout_default = controls[layout_name]["default"]
    layouts = [_change(page, layout_name, other if k % 2 == 0 else layout_default) for k in range(repeats)]
    return {
        "frames": info["frames"],
        "value": (name, statistics.median(v["first"] for v in values), statistics.median(v["loop"] for v in values)),
        "streaming": streaming,
        "kept": kept,
        "layout": (
            layout_name,
            statistics.median(v["first"] for v in layouts),
            statistics.median(v["loop"] for v in layouts),
            all(v["said"].startswith("rebuilt:") for v in layouts),
        ),
    }


def run(args) -> int:
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        raise OutputError("fx bench studio needs Playwright: pip install -e '.[test]'") from None
    if not Path(CHROMIUM).exists():
        raise OutputError(f"fx bench studio needs Chromium at {CHROMIUM}: apt-get install chromium")
    from fx.studio.process import start

    rows = []
    with tempfile.TemporaryDirectory() as folder, sync_playwright() as driver:
        studio = start(Path(folder), args.presets[0])
        browser = driver.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1400, "height": 1000})
            for preset in args.presets:
                rows.append((preset, measure(page, studio.base, preset, args.repeats)))
        finally:
            browser.close()
            studio.stop()
    print(f"fx studio, as its page sees it (medians of {args.repeats} changes; preview 320x240; seconds)")
    print(f"targets: first frame <= {FIRST_FRAME_TARGET_S} s, the whole loop <= {LOOP_TARGET_S} s")
    print(
        f"(mid-stream: the first frame of a value change made while the one before it streams, after its first "
        f"{STREAMED_FRAMES} frames, as in a drag)"
    )
    print(
        "| preset | frames | value change | first frame | loop | mid-stream | layout change | first frame | loop "
        "| page says |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for preset, row in rows:
        name, first, loop = row["value"]
        layout, layout_first, layout_loop, said = row["layout"]
        print(
            f"| {preset} | {row['frames']} | {name} | {first:.2f} | {loop:.2f} | {row['streaming']:.2f} | {layout} | "
            f"{layout_first:.2f} | {layout_loop:.2f} | {'rebuilt' if said else 'NOT SAID'} |"
        )
    kept_rows = [(preset, change) for preset, row in rows for change in row["kept"]]
    if kept_rows:
        print(
            "\nchanges that keep a pre-rolled frame 0 (drawing parameters, and motion from frame 0 on: "
            "the pre-roll not simulated again)"
        )
        print("| preset | change | first frame | loop | server says |")
        print("|---|---|---|---|---|")
        for preset, (name, first, loop, said) in kept_rows:
            print(f"| {preset} | {name} | {first:.2f} | {loop:.2f} | {'frame 0 kept' if said else 'NOT SAID'} |")
    return 0
