"""`fx studio` in a real browser (headless Chromium from Debian's `chromium`, driven by Playwright): for
every preset, open the page, drag a slider and see the preview and the command line change, type a
bad value and see the command line's message beside its control, click Render and find the file,
reload the URL and get the same values back. (How fast it answers is measured, in the same browser
and from the page's own clock, by `fx bench studio`, not here.)"""

import os
from pathlib import Path

import pytest
import studio_server

import effects
from fx.bench.studio import CHROMIUM, CHROMIUM_ARGS
from fx.errors import ParameterError

if not Path(CHROMIUM).exists():
    if os.environ.get("FX_REQUIRE_BROWSER"):
        raise RuntimeError(f"no Chromium at {CHROMIUM}: install Debian's chromium (CI does)")
    pytest.skip("no Chromium: install Debian's chromium package to run the browser tests", allow_module_level=True)
playwright = pytest.importorskip("playwright.sync_api")

# per preset: a slider to drag to its end, and a bad value to type into a number box
CASES = {
    "fireworks": ("look.exposure", "burst.count", "99999"),
    "confetti": ("flake.width", "cannon.speed", "-1"),
    "rain": ("look.exposure", "drops.rate", "lots"),
    "dust": ("beam.brightness", "motes.alpha", "2"),
    "hair": ("head.sway", "strands.nodes", "1"),
}

FRAME_PIXELS = """async (k) => {
  const bitmap = await createImageBitmap(window.fxStudio.jpegs[k]);  // as the player decodes it
  const canvas = new OffscreenCanvas(bitmap.width, bitmap.height);
  const context = canvas.getContext("2d");
  context.drawImage(bitmap, 0, 0);
  return Array.from(context.getImageData(0, 0, bitmap.width, bitmap.height).data);
}"""
PREVIEW_DONE = """(after) => {
  const s = window.fxStudio;
  if (!(s.doneId === s.previewId && s.previewId > after) || s.jpegs.length !== s.total) return false;
  for (let k = 0; k < s.total; k++) if (!s.jpegs[k]) return false;  // arrived, every one
  return s.frames[0] !== undefined;  // and the first drawn
}"""


@pytest.fixture(scope="module")
def studio(tmp_path_factory):
    running = studio_server.start(tmp_path_factory.mktemp("studio-browser"), "fireworks")
    yield running
    running.stop()


@pytest.fixture(scope="module")
def browser():
    with playwright.sync_playwright() as driver:
        chromium = driver.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        yield chromium
        chromium.close()


@pytest.fixture
def page(browser):
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    errors = []
    page.on("pageerror", lambda error: errors.append(str(error)))
    yield page
    page.close()
    assert not errors, errors  # the page's script raised


def wait_for_preview(page, after: int = 0) -> int:
    page.wait_for_function(PREVIEW_DONE, arg=after, timeout=120_000)
    return page.evaluate("window.fxStudio.previewId")


def mean_difference(a: list, b: list) -> float:
    return sum(abs(x - y) for x, y in zip(a, b)) / len(a)


def cli_message(preset: str, name: str, text: str) -> str:
    """What `fx render PRESET --set NAME=TEXT` says of the value."""
    with pytest.raises(ParameterError) as refused:
        effects.get(preset).parameters(sets=[f"{name}={text}"])
    return str(refused.value)


@pytest.mark.parametrize("preset", sorted(CASES))
def test_tweak_see_it_render_it_reload_it(studio, page, preset, tmp_path):
    slider_name, bad_name, bad_value = CASES[preset]
    page.goto(f"{studio.base}/?preset={preset}")
    first = wait_for_preview(page)
    assert page.locator("#command").inner_text() == f"fx render {preset}"
    last = page.evaluate("window.fxStudio.total") - 1
    before = page.evaluate(FRAME_PIXELS, last)

    # drag: the slider to its end; the preview re-renders and the command line follows
    page.locator(f'.row[data-name="{slider_name}"] input[type=range]').press("End")
    changed = wait_for_preview(page, first)
    after = page.evaluate(FRAME_PIXELS, last)
    assert mean_difference(before, after) > 2.0  # the last frame looks different (0..255 per channel)
    value = page.locator(f'.row[data-name="{slider_name}"] input.value').input_value()
    command = page.locator("#command").inner_text()
    assert f"--set {slider_name}={float(value)!r}" in command
    assert f"{slider_name.split('.')[1]} = {float(value)!r}" in page.locator("#toml").inner_text()

    # a bad value: the command line's message beside its control; the preview keeps its state
    box = page.locator(f'.row[data-name="{bad_name}"] input.value')
    box.fill(bad_value)
    box.press("Tab")
    error = page.locator(f'.row[data-name="{bad_name}"] .error')
    error.wait_for(state="visible", timeout=30_000)
    assert error.inner_text() == cli_message(preset, bad_name, bad_value)
    assert page.locator("#command").inner_text() == command
    assert page.evaluate("window.fxStudio.doneId") == changed and page.evaluate(FRAME_PIXELS, last) == after

    # Render: refused while a box shows a refused value; its name's double-click brings back the default
    page.locator("#render-size").fill("96x72")
    page.locator("#render").click()
    assert page.locator("#output-error").inner_text() == f"not rendered: {error.inner_text()}"
    page.locator(f'.row[data-name="{bad_name}"] label').dblclick()
    wait_for_preview(page, changed)
    assert error.inner_text() == "" and page.locator("#output-error").inner_text() == ""
    assert page.locator("#command").inner_text() == f"{command} --size 96x72"  # bad_name was at its default

    # Render: the full output into out/, linked from the page
    page.locator("#render").click()
    link = page.locator("#written a")
    link.wait_for(timeout=120_000)
    assert link.inner_text() == f"out/{preset}.gif" and (studio.folder / "out" / f"{preset}.gif").stat().st_size > 0

    # the URL holds the state: a reload restores the same values
    assert f"{slider_name}=" in page.url
    page.screenshot(path=str(tmp_path / f"{preset}.png"))
    page.reload()
    wait_for_preview(page)
    assert page.locator(f'.row[data-name="{slider_name}"] input.value').input_value() == value
    assert page.locator("#command").inner_text() == f"{command} --size 96x72"  # the URL keeps Render's size too


def test_the_seed_box_and_new_seed_button(studio, page):
    page.goto(f"{studio.base}/?preset=fireworks&seed=5")
    first = wait_for_preview(page)
    assert page.locator("#seed").input_value() == "5" and "--seed 5" in page.locator("#command").inner_text()
    page.locator("#new-seed").click()
    wait_for_preview(page, first)
    seed = int(page.locator("#seed").input_value())
    assert f"--seed {seed}" in page.locator("#command").inner_text() or seed == 0
    assert f"seed={seed}" in page.url or seed == 0


def test_a_list_parameter_is_a_group_of_checkboxes(studio, page):
    page.goto(f"{studio.base}/?preset=fireworks")
    first = wait_for_preview(page)
    page.locator('.row[data-name="burst.patterns"] input[value="willow"]').uncheck()
    wait_for_preview(page, first)
    assert '--set \'burst.patterns=["peony", "ring", "crossette"]\'' in page.locator("#command").inner_text()
    assert "burst.patterns=peony%2Cring%2Ccrossette" in page.url


def test_snapshot_saves_the_frame_shown(studio, page):
    page.goto(f"{studio.base}/?preset=fireworks&frames=20")
    wait_for_preview(page)
    page.locator("#play").click()  # pause
    page.locator("#scrubber").fill("9")
    assert page.locator("#frame-label").inner_text() == "frame 10 / 20"
    page.locator("#snapshot").click()
    link = page.locator("#written a")
    link.wait_for(timeout=60_000)
    assert link.inner_text() == "out/fireworks-frame10.npz"
    assert (studio.folder / "out" / "fireworks-frame10.npz").stat().st_size > 0


def test_a_link_with_a_bad_value_renders_the_rest_and_says_what_it_left_out(studio, page):
    page.goto(f"{studio.base}/?preset=fireworks&burst.count=lots&burst.palette=gold&bogus=1")
    wait_for_preview(page)
    problem = page.locator("#problem")
    assert (
        "left out of the link: burst.count=lots: input should be a valid integer"
        in problem.inner_text().splitlines()[1]
    )
    assert page.locator('.row[data-name="burst.count"] input.value').input_value() == "260"  # its default
    assert page.locator("#command").inner_text() == "fx render fireworks --set burst.palette=gold"


def test_a_refused_render_size_says_why_and_the_buttons_work_again(studio, page):
    page.goto(f"{studio.base}/?preset=rain&frames=6")
    wait_for_preview(page)
    page.locator("#render-size").fill("10x10")
    page.locator("#render").click()
    error = page.locator("#output-error")
    error.wait_for(state="visible", timeout=30_000)
    assert error.inner_text() == "size 10x10 is not allowed: width=10 is not allowed; use an integer in [16, 4096]"
    assert page.locator("#render").is_enabled() and page.locator("#snapshot").is_enabled()
    page.locator("#render-size").fill("160x")
    assert error.inner_text() == ""  # the message was of the size before this one
    page.locator("#render").click()
    page.wait_for_function("() => document.getElementById('output-error').textContent !== ''")
    assert error.inner_text() == "size '160x' is not allowed; use WIDTHxHEIGHT, e.g. 640x360"
    page.locator("#render-size").fill("64x48")
    page.locator("#render").click()
    page.locator("#written a").wait_for(timeout=60_000)
    assert error.inner_text() == ""


PLAYER_WRITES = """async (ms) => {
  // DOM mutations of the player's labels and rAF callbacks the page asks for, over ms
  let mutations = 0, frames = 0;
  const observer = new MutationObserver((records) => { mutations += records.length; });
  for (const id of ["frame-label", "fps-label"]) {
    observer.observe(document.getElementById(id), { childList: true, characterData: true, subtree: true });
  }
  const original = window.requestAnimationFrame;
  window.requestAnimationFrame = (callback) => { frames += 1; return original(callback); };
  const start = performance.now();
  await new Promise((done) => setTimeout(done, ms));
  const seconds = (performance.now() - start) / 1000;
  window.requestAnimationFrame = original;
  observer.disconnect();
  return { mutations, frames, seconds, playhead: window.fxStudio.playhead };
}"""


def test_the_player_keeps_time_writes_only_what_changes_and_rests_when_paused(studio, page):
    page.goto(f"{studio.base}/?preset=fireworks&frames=20")
    wait_for_preview(page)
    playing = page.evaluate(PLAYER_WRITES, 2000)
    # it plays at the preview's 30 fps: the frame label changes with each frame, the fps label never
    shown = 30 * playing["seconds"]
    assert 0.9 * shown - 2 <= playing["mutations"] <= 1.05 * shown + 2 and playing["frames"] >= shown
    page.locator("#play").click()  # pause
    page.wait_for_timeout(100)  # the tick already asked for runs once more, and asks for none
    paused = page.evaluate(PLAYER_WRITES, 500)
    assert (paused["mutations"], paused["frames"]) == (0, 0)
    page.locator("#play").click()  # play again: the player ticks and moves on
    again = page.evaluate(PLAYER_WRITES, 500)
    assert again["frames"] > 0 and again["mutations"] > 0 and again["playhead"] != paused["playhead"]


DRAG_WITH_A_PAUSE = """async (name) => {
  // a drag that pauses long enough for one position to be sent, then moves on at once: the server's
  // answer to the position sent comes while the next one waits for the debounce
  const slider = document.querySelector(`.row[data-name="${name}"] input[type=range]`);
  const s = window.fxStudio;
  const at = (fraction) => Number(slider.min) + fraction * (Number(slider.max) - Number(slider.min));
  const move = (fraction) => { slider.value = at(fraction); slider.dispatchEvent(new Event("input")); };
  const before = s.previewId;
  move(0.7);
  while (s.previewId === before) await new Promise((done) => setTimeout(done, 1));  // sent
  move(0.4);
}"""


def test_the_end_of_a_drag_is_what_renders_and_what_the_command_says(studio, page):
    page.goto(f"{studio.base}/?preset=fireworks&frames=10")
    first = wait_for_preview(page)
    page.evaluate(DRAG_WITH_A_PAUSE, "launch.speed")
    page.wait_for_function("(after) => window.fxStudio.previewId > after + 1", arg=first, timeout=30_000)
    wait_for_preview(page, first + 1)
    shown = float(page.locator('.row[data-name="launch.speed"] input.value').input_value())
    assert page.evaluate("window.fxStudio.values['launch.speed']") == shown
    assert f"--set launch.speed={shown!r}" in page.locator("#command").inner_text()
    assert f"launch.speed={shown!r}" in page.url


def test_a_change_while_paused_stays_on_the_frame_shown(studio, page):
    page.goto(f"{studio.base}/?preset=fireworks&frames=20")
    first = wait_for_preview(page)
    page.locator("#play").click()  # pause
    page.locator("#scrubber").fill("12")
    box = page.locator('.row[data-name="look.exposure"] input.value')
    box.fill("2.5")
    box.press("Tab")
    shown = """(after) => {
      const s = window.fxStudio;  // the new preview done, and its frame 13 decoded to be drawn
      return s.doneId === s.previewId && s.previewId > after && s.frames[12] !== undefined;
    }"""
    page.wait_for_function(shown, arg=first, timeout=60_000)
    assert page.locator("#frame-label").inner_text() == "frame 13 / 20"
    assert page.evaluate("window.fxStudio.playhead") == 12 and not page.evaluate("window.fxStudio.playing")


def test_a_link_with_several_bad_values_says_each_it_left_out(studio, page):
    page.goto(f"{studio.base}/?preset=rain&seed=abc&frames=0&bogus=1")
    wait_for_preview(page)
    problem = page.locator("#problem").inner_text()
    lines = problem.splitlines()
    assert len(lines) == 3 and all(line.startswith("left out of the link: ") for line in lines), problem
    for said in ("seed='abc'", "frames=0", "'bogus'"):
        assert said in problem, problem
    assert page.locator("#command").inner_text() == "fx render rain"


def test_the_command_line_reproduces_what_render_writes(studio, page):
    page.goto(f"{studio.base}/?preset=fireworks&frames=4")
    wait_for_preview(page)
    assert page.locator("#notice").is_hidden()  # "loading fireworks…" went with the first frame
    page.locator("#render-size").fill("96x72")
    page.locator("#render-format").select_option("webp")
    assert page.locator("#command").inner_text() == "fx render fireworks --frames 4 --size 96x72 -o out/fireworks.webp"
    page.locator("#render").click()
    page.locator("#written a").wait_for(timeout=60_000)
    assert page.locator("#written a").inner_text() == "out/fireworks.webp"
    page.locator("#render-size").fill("512x384")
    page.locator("#render-format").select_option("gif")
    assert page.locator("#command").inner_text() == "fx render fireworks --frames 4"


def test_the_other_strand_solver_s_parameters_are_greyed_out(studio, page):
    page.goto(f"{studio.base}/?preset=hair&frames=2")
    first = wait_for_preview(page)

    def inactive(name):
        return "inactive" in page.locator(f'.row[data-name="{name}"]').get_attribute("class").split()

    assert inactive("strands.stiffness") and not inactive("strands.rigidity")
    page.locator('.row[data-name="strands.solver"] select').select_option("springs")
    wait_for_preview(page, first)
    assert not inactive("strands.stiffness") and inactive("strands.rigidity")
    title = page.locator('.row[data-name="strands.rigidity"]').get_attribute("title")
    assert title == "not used: applies when strands.solver = ftl"


def test_a_refused_value_then_render_at_once_keeps_the_last_good_state(studio, page):
    page.goto(f"{studio.base}/?preset=fireworks&frames=4")
    wait_for_preview(page)
    box = page.locator('.row[data-name="look.exposure"] input.value')
    box.fill("-5")
    page.locator("#render").click()  # the box's change sends a preview, the click a render just after it
    kept = """() => document.getElementById('status').textContent.startsWith('not rendered')
      && window.fxStudio.values['look.exposure'] === 1.0"""  # the last good value, not -5
    page.wait_for_function(kept, timeout=60_000)
    # whichever came first, the refused preview's answer or the click, nothing is rendered and the row says why
    page.wait_for_function("() => document.getElementById('output-error').textContent.startsWith('not rendered')")
    assert page.locator('.row[data-name="look.exposure"] .error').inner_text().startswith("look.exposure=-5")
    assert page.locator("#output-error").inner_text().startswith("not rendered: look.exposure=-5")
    assert page.locator("#render").is_enabled()  # the refused render let the buttons go
    assert page.locator("#written").inner_text() == ""


def test_render_is_refused_while_a_box_shows_a_refused_value(studio, page):
    page.goto(f"{studio.base}/?preset=fireworks&frames=4")
    wait_for_preview(page)
    box = page.locator('.row[data-name="look.exposure"] input.value')
    box.fill("-5")
    box.press("Enter")  # the preview's refusal comes back before Render is clicked
    page.wait_for_function("() => document.getElementById('status').textContent.startsWith('not rendered')")
    before = sorted(studio.folder.rglob("*"))
    page.locator("#snapshot").click()
    assert page.locator("#output-error").inner_text().startswith("not saved: look.exposure=-5")
    page.locator("#render").click()
    assert page.locator("#output-error").inner_text().startswith("not rendered: look.exposure=-5")
    assert page.locator("#render").is_enabled() and page.locator("#written").inner_text() == ""
    assert box.input_value() == "-5"  # what was typed stays, to be fixed
    page.wait_for_timeout(500)  # time enough for a request that did go out to be checked and begin
    assert sorted(studio.folder.rglob("*")) == before


def test_a_refused_value_stays_with_its_error_while_other_controls_change(studio, page):
    page.goto(f"{studio.base}/?preset=fireworks&frames=4")
    first = wait_for_preview(page)
    count = page.locator('.row[data-name="burst.count"] input.value')
    count.fill("99999")
    count.press("Enter")
    page.wait_for_function("() => document.getElementById('status').textContent.startsWith('not rendered')")
    page.locator('.row[data-name="look.exposure"] input[type=range]').press("End")  # another control changes
    wait_for_preview(page, first)
    error = page.locator('.row[data-name="burst.count"] .error')
    assert count.input_value() == "99999" and error.inner_text() == cli_message("fireworks", "burst.count", "99999")
    page.locator("#render").click()
    assert page.locator("#output-error").inner_text().startswith("not rendered: burst.count=99999")
    page.locator('.row[data-name="burst.count"] label').dblclick()  # put right: back to its default
    wait_for_preview(page, page.evaluate("window.fxStudio.previewId") - 1)
    default = page.evaluate("window.fxStudio.controls['burst.count'].control.default")
    assert error.inner_text() == "" and count.input_value() == str(default)


def test_a_fresh_page_is_not_told_of_the_layout_another_page_left(studio, page):
    page.goto(f"{studio.base}/?preset=fireworks&frames=4&burst.count=400")  # the warm effect's layout now
    wait_for_preview(page)
    page.locator("#render-size").fill("96x72")
    page.locator("#render").click()
    page.locator("#written a").wait_for(timeout=120_000)
    shown = page.evaluate("window.fxStudio.previewId")
    page.locator("#preset").select_option("rain")  # another effect: the last render's line goes
    wait_for_preview(page, shown)
    assert page.locator("#written").inner_text() == ""
    page.goto(f"{studio.base}/?preset=fireworks&frames=4&burst.count=400")
    wait_for_preview(page)
    page.add_init_script(NOTICES)
    page.goto(f"{studio.base}/?preset=fireworks&frames=4")  # a fresh page, at the default burst.count
    wait_for_preview(page)
    notices = page.evaluate("window.notices")
    assert notices and not any(text.startswith("rebuilt") for text in notices), notices
    page.locator('.row[data-name="burst.count"] input.value').fill("300")  # a layout change it makes itself
    page.locator('.row[data-name="burst.count"] input.value').press("Enter")
    page.wait_for_function("() => window.notices.some((text) => text.startsWith('rebuilt: burst.count'))")


NOTICES = """window.notices = [];
document.addEventListener("DOMContentLoaded", () => {
  const notice = document.getElementById("notice");
  new MutationObserver(() => window.notices.push(notice.textContent)).observe(notice, { childList: true });
});"""


def test_the_url_keeps_render_s_size_and_format(studio, page):
    page.goto(f"{studio.base}/?preset=fireworks&frames=4")
    wait_for_preview(page)
    page.locator("#render-size").fill("160x120")
    page.locator("#render-size").press("Tab")
    page.locator("#render-format").select_option("webp")
    assert "size=160x120" in page.url and "format=webp" in page.url
    command = page.locator("#command").inner_text()
    assert command.endswith("--size 160x120 -o out/fireworks.webp")
    page.reload()
    wait_for_preview(page)
    assert page.locator("#render-size").input_value() == "160x120"
    assert page.locator("#render-format").input_value() == "webp"
    assert page.locator("#command").inner_text() == command
    page.goto(f"{studio.base}/?preset=fireworks&frames=4&format=avi")  # one the page cannot write
    wait_for_preview(page)
    assert page.locator("#problem").inner_text().startswith('no format "avi" here; Render writes one of gif')
    assert page.locator("#render-format").input_value() == "gif" and "format=" not in page.url


def test_the_command_line_wraps_between_words_only(studio, page):
    page.set_viewport_size({"width": 900, "height": 900})
    sets = "&".join(f"{name}={value}" for name, value in [("burst.speed", 20), ("launch.speed", 40), ("spark.life", 2)])
    page.goto(f"{studio.base}/?preset=fireworks&frames=4&{sets}&look.exposure=2")
    wait_for_preview(page)
    command = page.locator("#command")
    assert command.inner_text().count("--set") == 4
    lines = page.evaluate("""() => {
      const words = [...document.querySelectorAll('#command .word')];
      return { tops: new Set(words.map((w) => Math.round(w.getBoundingClientRect().top))).size,
               broken: words.filter((w) => w.getClientRects().length > 1).map((w) => w.textContent) };
    }""")
    assert lines["tops"] > 1 and lines["broken"] == []  # it does wrap, and no word is cut in two
