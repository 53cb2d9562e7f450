"""`fx render --watch`: a saved TOML re-tunes and renders again (nothing compiled), a saved effect file
is loaded anew, a broken save is one error line that leaves the last good file, and Ctrl-C stops it."""

import os
import queue
import signal
import subprocess
import sys
import threading
import time

import pytest
from PIL import Image
from test_own_effects import readme_example


class Watching:
    """`fx render ... --watch` in a subprocess, its stdout and stderr lines read as they come."""

    def __init__(self, folder, *args):
        self.process = subprocess.Popen(
            [sys.executable, "-m", "fx", "render", *args, "--watch"],
            cwd=folder,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=dict(os.environ, CI="1"),
        )
        self.lines: queue.Queue = queue.Queue()
        for name in ("stdout", "stderr"):
            stream = getattr(self.process, name)
            threading.Thread(target=self._read, args=(name, stream), daemon=True).start()

    def _read(self, name, stream):
        for line in stream:
            self.lines.put((name, line.rstrip("\n")))

    def next(self, timeout: float = 120.0) -> tuple:
        return self.lines.get(timeout=timeout)

    def stop(self) -> int:
        self.process.send_signal(signal.SIGINT)
        return self.process.wait(timeout=30)


def save(path, text: str) -> None:
    time.sleep(0.05)  # a new modification time even on a coarse clock
    path.write_text(text)


def test_watch_re_tunes_reloads_and_keeps_the_last_good_file(tmp_path):
    effect = tmp_path / "sparkler.py"
    effect.write_text(readme_example())
    params = tmp_path / "p.toml"
    params.write_text("rate = 300.0\n")
    watching = Watching(tmp_path, "sparkler.py", "--params", "p.toml", "--frames", "4", "--size", "64x48")
    try:
        stream, line = watching.next()
        assert stream == "stdout" and line.startswith("wrote out/sparkler.gif in ")
        assert line.endswith("; watching sparkler.py and p.toml (Ctrl-C stops)")
        gif = tmp_path / "out" / "sparkler.gif"
        first = gif.read_bytes()

        save(params, "rate = 900.0\nspeed = 2.0\n")
        stream, line = watching.next()
        assert stream == "stdout" and line.startswith("re-tuned rate=900.0, speed=2.0 (")
        assert "nothing compiled); wrote out/sparkler.gif in " in line
        assert gif.read_bytes() != first and Image.open(gif).size == (64, 48)
        retuned = gif.read_bytes()

        save(params, "rate = [\n")
        stream, line = watching.next()
        assert stream == "stderr" and line.startswith("fx: error: parameter file 'p.toml' is not valid TOML")
        assert gif.read_bytes() == retuned  # the last good file stays

        save(params, "rate = 5e9\n")
        stream, line = watching.next()
        said = "rate=5000000000.0 in parameter file 'p.toml', line 1: input should be less than or equal to 20000"
        assert (stream, line) == ("stderr", f"fx: error: {said} (allowed: [0.0, 20000.0] 1/s)")

        save(params, "rate = 900.0\nspeed = 2.0\n")
        stream, line = watching.next()  # the refused values never took: these are the ones it has
        assert stream == "stdout" and line.startswith("nothing changed; restarted at frame 0; wrote out/sparkler.gif")
        params.unlink()
        assert watching.next() == ("stderr", "fx: p.toml is gone; waiting for it to come back")
        save(params, "rate = 900.0\nspeed = 2.0\n")
        stream, line = watching.next()
        assert stream == "stdout" and line.startswith("nothing changed; restarted at frame 0; wrote out/sparkler.gif")

        save(effect, readme_example().replace("(0.3 * params.life, params.life)", "(0.1 * params.life, params.life)"))
        stream, line = watching.next()
        assert stream == "stdout" and line.startswith("reloaded sparkler.py (") and "wrote out/sparkler.gif" in line

        save(effect, "def broken(:\n")
        stream, line = watching.next()
        assert (stream, line) == ("stderr", "fx: error: effect file 'sparkler.py' failed to load: SyntaxError: "
                                            "invalid syntax (line 1)")  # fmt: skip

        source = readme_example().replace(
            "    sparks = fx.Particles(", "    undefined_name\n    sparks = fx.Particles("
        )
        save(effect, source)  # the effect's own code fails when it builds: one line, and watching goes on
        stream, line = watching.next()
        assert stream == "stderr"
        assert line.startswith("fx: error: effect file 'sparkler.py' failed: NameError: name 'undefined_name' is not")
        assert line.endswith(f"(line {source.splitlines().index('    undefined_name') + 1})")
    finally:
        code = watching.stop()
    assert code == 0
    assert [p.name for p in (tmp_path / "out").iterdir()] == ["sparkler.gif"]  # no temporary left


@pytest.mark.parametrize("args", [("fireworks",), ("fireworks", "--frames", "3")])
def test_watch_without_a_file_to_watch_is_refused(tmp_path, args):
    done = subprocess.run(
        [sys.executable, "-m", "fx", "render", *args, "--watch"], cwd=tmp_path, capture_output=True, text=True
    )
    assert done.returncode == 2 and not (tmp_path / "out").exists()
    assert done.stderr == (
        "fx: error: --watch needs a file to watch: give --params FILE.toml, or an effect file (.py)\n"
    )


def test_watch_keeps_hairs_prerolled_scene_when_only_its_look_or_motion_changes(tmp_path):
    params = tmp_path / "h.toml"
    params.write_text("[strands]\ncount = 8\n")
    watching = Watching(tmp_path, "hair", "--params", "h.toml", "--frames", "2", "--size", "64x48")
    try:
        stream, line = watching.next()
        assert stream == "stdout" and line.startswith("wrote out/hair.gif in ")
        save(params, "[strands]\ncount = 8\n[look]\nspecular = 0.5\n")
        stream, line = watching.next()
        assert stream == "stdout"
        assert line.startswith("re-tuned look.specular=0.5; only the view changed: the pre-rolled scene kept (")
        save(params, "[strands]\ncount = 8\n[look]\nspecular = 0.5\n[head]\nsway = 0.2\n")
        stream, line = watching.next()
        assert stream == "stdout"
        assert line.startswith("re-tuned head.sway=0.2; the pre-roll does not read these: its frame 0 kept (")
        save(params, "[strands]\ncount = 8\nlength = 0.3\n[look]\nspecular = 0.5\n[head]\nsway = 0.2\n")
        stream, line = watching.next()
        assert stream == "stdout" and line.startswith("re-tuned strands.length=0.3 (") and "kept" not in line
    finally:
        code = watching.stop()
    assert code == 0
