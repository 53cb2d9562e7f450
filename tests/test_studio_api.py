"""`fx studio` without a browser: its HTTP API and WebSocket protocol against the real server in a
subprocess (the page's own requests, bad ones, foreign hosts and origins, path traversal, oversized
and random messages), what a preview streams, cancellation, Render, Snapshot and effect-file edits."""

import io
import json
import shutil
import socket
import subprocess
import sys
import time

import httpx
import numpy as np
import pytest
import studio_server
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from PIL import Image
from websockets.exceptions import InvalidStatus

import effects
import fx
from fx.studio import requests

pytestmark = pytest.mark.filterwarnings("ignore::DeprecationWarning")


@pytest.fixture(scope="module")
def studio(tmp_path_factory):
    folder = tmp_path_factory.mktemp("studio")
    shutil.copy(studio_server.EFFECTS / "wobbly.py", folder / "wobbly.py")
    running = studio_server.start(folder, "wobbly.py")
    yield running
    running.stop()


@pytest.fixture
def client(studio):
    socket = studio.socket()
    yield socket
    socket.close()


def get(studio, path: str, **headers):
    return httpx.get(studio.base + path, headers=headers, timeout=60)


def decoded(jpeg: bytes) -> np.ndarray:
    return np.asarray(Image.open(io.BytesIO(jpeg)).convert("RGB"))


# HTTP


def test_the_page_and_its_files_are_served_from_the_package(studio):
    page = get(studio, "/")
    assert page.status_code == 200 and page.headers["content-type"].startswith("text/html")
    assert '<script src="/static/studio.js">' in page.text and "http" not in page.text.split("<body>")[1]  # no CDN
    for name, kind in (("studio.js", "text/javascript"), ("studio.css", "text/css")):
        response = get(studio, f"/static/{name}")
        assert response.status_code == 200 and response.headers["content-type"].startswith(kind)


def test_the_presets_and_their_parameter_trees(studio):
    listed = get(studio, "/api/presets").json()
    keys = [entry["key"] for entry in listed]
    assert keys == ["wobbly.py", *effects.names()]  # the file named on the command line first
    fireworks = get(studio, "/api/presets/fireworks").json()
    controls = {c["name"]: c for section in fireworks["sections"] for c in section["controls"]}
    assert [s["name"] for s in fireworks["sections"]] == ["launch", "burst", "spark", "smoke", "skyline", "look"]
    count = controls["burst.count"]
    assert (count["kind"], count["min"], count["max"], count["default"], count["layout"]) == ("int", 1, 5000, 260, True)
    assert count["log"] and count["help"] == "sparks per burst (stars for crossette)"
    assert controls["launch.speed"]["unit"] == "m/s" and controls["launch.speed"]["kind"] == "float"
    assert controls["burst.palette"] == {
        **controls["burst.palette"],
        "kind": "choice",
        "choices": ["classic", "gold", "ice"],
    }
    assert controls["burst.patterns"]["kind"] == "choices"
    assert get(studio, "/api/presets/nope").status_code == 404


@pytest.mark.parametrize(
    "path",
    [
        "/static/../server.py",
        "/static/..%2fserver.py",
        "/static/%2e%2e%2f__init__.py",
        "/static/index.html",  # served as /, not as a static file
        "/static//etc/passwd",
        "/out/../wobbly.py",
        "/out/..%2fwobbly.py",
        "/out/%2e%2e/wobbly.py",
        "/out/.hidden",
        "/out/nothing.gif",
        "/out/fireworks.gif%00.txt",
        "/../../etc/passwd",
    ],
)
def test_no_path_reaches_a_file_outside_its_own(studio, path):
    response = httpx.get(studio.base + path, timeout=30)
    assert response.status_code == 404
    assert "WobblyParams" not in response.text and "root:" not in response.text


@pytest.mark.parametrize("host", ["evil.example", "evil.example:8765", "127.0.0.1.evil.example", "localhost.evil"])
def test_a_foreign_host_header_is_refused(studio, host):
    response = get(studio, "/api/presets", host=host)
    assert response.status_code == 403 and "is not this studio's" in response.text


def test_a_foreign_origin_is_refused_and_its_own_page_is_not(studio):
    assert get(studio, "/api/presets", origin="http://evil.example").status_code == 403
    port = studio.base.rsplit(":", 1)[1]
    other_app = f"http://127.0.0.1:{int(port) + 1}"  # another local web app's page: same host, another port
    assert get(studio, "/api/presets", origin=other_app).status_code == 403
    assert get(studio, "/api/presets", origin=studio.base).status_code == 200
    with pytest.raises(InvalidStatus):
        studio.socket(Origin="http://evil.example")
    with pytest.raises(InvalidStatus):
        studio.socket(Host="evil.example")


def check(studio, body):
    return httpx.post(studio.base + "/api/check", content=body, timeout=30)


@pytest.mark.parametrize(
    "body, status, key, message",
    [
        (b"not json", 400, None, "not JSON"),
        (b"[" * 60000, 400, None, "nests too deeply"),
        (b"[1, 2]", 422, None, "must be a JSON object"),
        (json.dumps({"type": "explode", "id": 1, "preset": "fireworks"}), 422, "type", "type='explode'"),
        (json.dumps({"type": "preview", "id": -1, "preset": "fireworks"}), 422, "id", "id=-1"),
        (json.dumps({"type": "preview", "id": 1, "preset": "../etc"}), 422, "preset", "preset='../etc'"),
        (json.dumps({"type": "preview", "id": 1, "preset": "fireworks", "values": [1]}), 422, "values", "values="),
        (
            json.dumps({"type": "preview", "id": 1, "preset": "fireworks", "values": {"burst.count": 99999}}),
            422,
            "burst.count",
            "burst.count=99999: input should be less than or equal to 5000 (allowed: [1, 5000])",
        ),
        (
            json.dumps({"type": "preview", "id": 1, "preset": "fireworks", "values": {"burst.cont": 9}}),
            422,
            "burst.cont",
            "did you mean 'burst.count'?",
        ),
        (
            json.dumps({"type": "preview", "id": 1, "preset": "fireworks", "values": {"burst.patterns": ["x"]}}),
            422,
            "burst.patterns",
            "burst.patterns",
        ),
        (
            json.dumps({"type": "preview", "id": 1, "preset": "fireworks", "values": {"look.exposure": "nan"}}),
            422,
            "look.exposure",
            "look.exposure=nan is not allowed; use a finite number",  # a box's text, read as --set's is
        ),
        (json.dumps({"type": "preview", "id": 1, "preset": "fireworks", "seed": -3}), 422, "seed", "seed=-3"),
        (json.dumps({"type": "preview", "id": 1, "preset": "fireworks", "frames": 0}), 422, "frames", "frames=0"),
        (json.dumps({"type": "preview", "id": 1, "preset": "fireworks", "fps": "x"}), 422, "fps", "fps='x'"),
        (
            json.dumps({"type": "render", "id": 1, "preset": "fireworks", "size": [8, 8]}),
            422,
            "size",
            "size 8x8 is not allowed: width=8",
        ),
        (
            json.dumps({"type": "render", "id": 1, "preset": "fireworks", "size": "big"}),
            422,
            "size",
            "size 'big' is not allowed; use WIDTHxHEIGHT, e.g. 640x360",
        ),
        (json.dumps({"type": "render", "id": 1, "preset": "fireworks", "format": "exe"}), 422, "format", "format="),
        (b"x" * (requests.MAX_MESSAGE_BYTES + 1), 413, None, "too large"),
    ],
)
def test_a_bad_request_is_one_line_naming_the_value(studio, body, status, key, message):
    response = check(studio, body)
    assert response.status_code == status
    assert message in response.json()["error"] and response.json()["key"] == key
    assert "\n" not in response.json()["error"]


def test_a_good_request_gives_the_command_line_and_toml_that_reproduce_it(studio):
    values = {"burst.count": 400, "burst.palette": "gold", "burst.patterns": ["ring", "willow"]}
    body = json.dumps({"type": "preview", "id": 3, "preset": "fireworks", "values": values, "seed": 7, "frames": 60})
    answer = check(studio, body).json()
    assert answer["command"] == (
        'fx render fireworks --set burst.count=400 --set \'burst.patterns=["ring", "willow"]\' '
        "--set burst.palette=gold --frames 60 --seed 7"
    )
    assert '[burst]\ncount = 400\nspeed = 15.0\npatterns = ["ring", "willow"]\npalette = "gold"\n' in answer["toml"]


# WebSocket


def test_a_preview_streams_every_frame_as_jpeg_and_a_change_shows(client):
    first = client.send("preview", "fireworks", frames=40, size=[160, 120])
    messages, frames = client.until(first)
    assert messages["checked"][0]["command"] == "fx render fireworks --frames 40"
    assert "done" in messages and sorted(frames) == list(range(40))
    assert messages["tuned"][0]["built"] or messages["tuned"][0]["kernels"] == 0  # built once, then warm
    images = [decoded(frames[k]) for k in range(40)]
    assert images[0].shape == (120, 160, 3) and max(image.max() for image in images) > 100
    changed = client.send("preview", "fireworks", frames=40, size=[160, 120], values={"burst.palette": "ice"})
    messages, frames = client.until(changed)
    assert messages["tuned"][0]["summary"].startswith("re-tuned burst.palette='ice'")
    assert messages["tuned"][0]["kernels"] == 0 and not messages["tuned"][0]["layout"]
    ice = [decoded(frames[k]) for k in range(40)]
    assert max(np.abs(a.astype(int) - b).max() for a, b in zip(images, ice)) > 60  # another palette shows
    layout = client.send("preview", "fireworks", frames=5, size=[160, 120], values={"burst.count": 50})
    messages, _ = client.until(layout)
    assert messages["tuned"][0]["layout"] == ["burst.count"]


def test_a_long_run_previews_its_first_frames(client):
    request_id = client.send("preview", "wobbly.py", frames=5000, size=[16, 16])
    messages, frames = client.until(request_id)
    assert "done" in messages and sorted(frames) == list(range(requests.MAX_PREVIEW_FRAMES))


def test_a_newer_change_cancels_an_older_preview(client):
    old = client.send("preview", "fireworks", frames=600, size=[320, 240], values={"spark.life": 2.0})
    while True:  # wait for the old one's first frame, so it is running when the new one comes
        item = client.message()
        if isinstance(item, tuple) and item[0] == old:
            break
    new = client.send("preview", "fireworks", frames=10, size=[320, 240])
    messages, frames = {}, {old: set(), new: set()}
    while "done" not in messages:
        item = client.message()
        if isinstance(item, tuple):
            frames[item[0]].add(item[1])
        elif item.get("id") == new:
            messages[item["type"]] = item
        else:
            assert not (item.get("id") == old and item["type"] == "done")
    assert frames[new] == set(range(10))
    assert len(frames[old]) < 300  # it stopped long before its 600 frames


@pytest.mark.parametrize(
    "text, message",
    [
        ("{", "must be JSON"),
        ("[]", "must be a JSON object"),
        ('"hi"', "must be a JSON object"),
        ("null", "must be a JSON object"),
        ('{"type": "preview"}', "id=None"),
        ('{"type": "preview", "id": 1e400, "preset": "fireworks"}', "id=inf"),
        ('{"type": "preview", "id": 1, "preset": "fireworks", "values": {"spark.life": NaN}}', "finite"),
        ('{"type": "preview", "id": 1, "preset": "fireworks", "values": {"burst": 3}}', "unknown parameter"),
        (
            '{"type": "preview", "id": 1, "preset": "fireworks", "size": [99999, 1]}',
            "size 99999x1 is not allowed: width=99999",
        ),
        ('{"type": "render", "id": 1, "preset": "fireworks", "frames": 99999999}', "frames=99999999"),
        ("x" * (requests.MAX_MESSAGE_BYTES + 1), "at most 65536 bytes"),
        ("[" * 60000, "nested at most a little"),
        ('{"type": "cancel", "id": "x"}', "cancel needs the id of a render"),
        (b"\x00\x01binary", "not binary"),
    ],
)
def test_a_bad_message_is_answered_and_the_socket_stays_open(client, text, message):
    client.raw(text)
    answer = client.message()
    assert answer["type"] == "invalid" and message in answer["message"]
    request_id = client.send("preview", "wobbly.py", frames=2, size=[32, 32])
    assert "done" in client.until(request_id)[0]


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    st.recursive(
        st.none() | st.booleans() | st.integers() | st.floats(allow_nan=False) | st.text(max_size=20),
        lambda children: st.lists(children, max_size=4) | st.dictionaries(st.text(max_size=12), children, max_size=5),
        max_leaves=12,
    )
)
def test_no_message_crashes_the_server(client, junk):
    message = junk
    if isinstance(junk, dict):  # a plausible envelope around it, so that deeper checks are reached too
        message = {"type": "preview", "id": 1, "preset": "wobbly.py", "frames": 1, "size": [16, 16], **junk}
    client.raw(json.dumps(message))
    while True:
        answer = client.message()
        if isinstance(answer, tuple):
            continue
        if answer["type"] in ("invalid", "done", "error", "written"):
            break
    assert answer["type"] != "error" or "internal error" not in answer["message"], answer


def test_an_effect_files_own_error_names_the_file_and_line(client):
    request_id = client.send("preview", "wobbly.py", frames=2, size=[32, 32], values={"fail": 1})
    error = client.until(request_id)[0]["error"][0]
    assert error["error"] == "KeyError" and "internal" not in error["message"]
    assert error["message"] == "effect file 'wobbly.py' failed: KeyError: 'no such bead' (line 18)"


def test_a_render_can_be_cancelled_and_writes_nothing(studio, client):
    request_id = client.send("render", "wobbly.py", frames=20000, size=[64, 48])
    while True:  # it has started
        item = client.message()
        if isinstance(item, dict) and item.get("type") == "progress":
            break
    client.raw(json.dumps({"type": "cancel", "id": request_id}))
    messages, _ = client.until(request_id, ends=("cancelled", "written", "error"))
    assert "cancelled" in messages and not (studio.folder / "out" / "wobbly.gif").exists()
    # read at once, though the render's thread holds the GIL: within a few frames, not thousands
    after = max((m["done"] for m in messages.get("progress", [])), default=item["done"]) - item["done"]
    assert after < 400, f"{after} frames were drawn after the cancel was sent"


def test_a_stability_error_is_its_message_and_the_next_change_works(client):
    bad = client.send("preview", "wobbly.py", frames=4, size=[32, 32], values={"ks": 1e6})
    messages, frames = client.until(bad)
    error = messages["error"][0]
    assert error["error"] == "StabilityError" and "exceeds the symplectic_euler stability bound" in error["message"]
    assert not frames
    good = client.send("preview", "wobbly.py", frames=4, size=[32, 32], values={"ks": 30.0})
    messages, frames = client.until(good)
    assert "done" in messages and len(frames) == 4


def test_render_writes_the_file_atomically_with_progress(studio, client):
    request_id = client.send("render", "fireworks", frames=12, size=[96, 72], values={"burst.palette": "gold"})
    messages, _ = client.until(request_id)
    written = messages["written"][0]
    assert written["paths"] == ["out/fireworks.gif"] and [m["done"] for m in messages["progress"]][-1] == 12
    gif = Image.open(studio.folder / "out" / "fireworks.gif")
    shown_ms = 0
    for k in range(gif.n_frames):  # identical neighbours merge, so count time, not frames
        gif.seek(k)
        shown_ms += gif.info["duration"]
    assert gif.size == (96, 72) and shown_ms == 400  # 12 frames at 30 fps
    served = get(studio, written["urls"][0])
    assert served.status_code == 200 and served.content == (studio.folder / "out" / "fireworks.gif").read_bytes()
    assert [p.name for p in (studio.folder / "out").iterdir() if p.name.startswith(".")] == []  # no temporary left


def test_a_refused_render_writes_nothing(studio, client):
    request_id = client.send("render", "fireworks", frames=100000, size=[4096, 4096])
    messages, _ = client.until(request_id)
    assert "would not fit in memory" in messages["error"][0]["message"] or "memory" in messages["error"][0]["message"]
    assert not (studio.folder / "out" / "fireworks.gif").exists() or "written" not in messages


def test_snapshot_saves_the_state_at_the_frame_shown(studio, client):
    request_id = client.send("snapshot", "fireworks", frame=9, values={"burst.count": 120}, seed=4)
    messages, _ = client.until(request_id)
    assert messages["written"][0]["paths"] == ["out/fireworks-frame9.npz"]
    saved = fx.load(studio.folder / "out" / "fireworks-frame9.npz")
    effect = effects.build("fireworks", {"burst.count": 120}, seed=4)
    for _ in range(9):
        effect.scene.advance()
    assert fx.compare(saved, effect.scene.snapshot()).equal  # the same state as a fresh run, bit for bit


def test_an_edited_effect_file_is_reloaded_and_the_page_told(studio, client):
    request_id = client.send("preview", "wobbly.py", frames=2, size=[32, 32])
    client.until(request_id)
    path = studio.folder / "wobbly.py"
    original = path.read_text()
    try:
        time.sleep(0.05)  # a new modification time
        path.write_text(original.replace('"how far the free bead', '"how far down the free bead'))
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:
            item = client.message()
            if isinstance(item, dict) and item["type"] == "reloaded":
                break
        controls = {c["name"]: c for s in item["preset"]["sections"] for c in s["controls"]}
        assert controls["drop"]["help"].startswith("how far down the free bead")
        path.write_text("def broken(:\n")
        while True:
            item = client.message()
            if isinstance(item, dict) and item["type"] == "error":
                break
        assert "failed to load: SyntaxError" in item["message"]
        assert get(studio, "/api/presets/wobbly.py").json()["name"] == "wobbly"  # the last good one stays
    finally:
        path.write_text(original)


# the command


def studio_command(folder, *args):
    return subprocess.run(
        [sys.executable, "-m", "fx", "studio", *args, "--no-browser"],
        cwd=folder,
        capture_output=True,
        text=True,
        timeout=120,
    )


@pytest.mark.parametrize(
    "args, message",
    [
        (["nope"], "fx: error: unknown preset 'nope' (presets: confetti, dust, fireworks, hair, rain;"),
        (["missing.py"], "fx: error: effect file 'missing.py' does not exist"),
        (["--port", "70000"], "fx: error: --port 70000 is out of range; use 0 to 65535 (0: any free port)"),
        (["--port", "x"], "fx: error: argument --port: 'x' is not a whole number; write one such as 120"),
        (["--out-dir", "no/such/folder"], "fx: error: --out-dir 'no/such/folder' cannot be made: 'no/such' does not"),
        (["--out-dir", "a_file"], "fx: error: --out-dir 'a_file' is a file; give a folder"),
    ],
)
def test_bad_arguments_are_one_line_and_nothing_is_written(tmp_path, args, message):
    (tmp_path / "a_file").write_text("")
    done = studio_command(tmp_path, *args)
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.startswith(message) and done.stderr.count("\n") == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file"]


def test_a_port_in_use_is_one_line(tmp_path):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        done = studio_command(tmp_path, "--port", str(port))
    assert done.returncode == 2
    expected = f"cannot listen on 127.0.0.1:{port} (Address already in use); choose another --port or --host"
    assert done.stderr == f"fx: error: {expected}\n"


def test_listening_beyond_this_machine_warns(tmp_path):
    running = studio_server.start(tmp_path, "rain", "--host", "0.0.0.0")
    try:
        assert get(running, "/api/presets/rain").status_code == 200
    finally:
        err = running.stop()
    assert "fx: warning: --host 0.0.0.0 lets other machines reach the studio and write into out/" in err


def test_the_first_preview_after_start_compiles_nothing(tmp_path):
    running = studio_server.start(tmp_path, "fireworks")  # a fresh process: its kernels are not loaded yet
    try:
        client = running.socket()
        first = client.send("preview", "fireworks", frames=30, size=list(requests.PREVIEW_SIZE))
        messages, frames = client.until(first)
        client.close()
    finally:
        running.stop()
    assert sorted(frames) == list(range(30))  # the frames where fireworks' bursts first spawn among them
    assert messages["tuned"][0]["kernels"] == 0 and messages["done"][0]["kernels"] == 0  # the warm-up loaded them


def test_a_new_page_is_not_told_what_another_page_changed(studio):
    other = studio.socket()
    other.until(other.send("preview", "fireworks", frames=2, size=[32, 24], values={"look.exposure": 2.0}))
    other.close()
    page = studio.socket()
    messages, _ = page.until(page.send("preview", "fireworks", frames=2, size=[32, 24]))
    page.close()
    summary = messages["tuned"][0]["summary"]  # not "re-tuned look.exposure=1.0": this page changed nothing
    assert summary.startswith("fireworks from the warm effect (") and summary.endswith(", nothing compiled)"), summary
