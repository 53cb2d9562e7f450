"""Your own effect, in one file outside the package: the README's example works everywhere a preset
does (fx render, show, snapshot, effects.build), and a broken file is one clear line."""

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import effects
import fx
import render

README = Path(__file__).resolve().parent.parent / "README.md"


def readme_example() -> str:
    """The complete effect file the README's "Write your own effect" section shows."""
    section = README.read_text().split("## Write your own effect", 1)[1]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


@pytest.fixture
def sparkler(tmp_path) -> Path:
    path = tmp_path / "sparkler.py"
    path.write_text(readme_example())
    return path


def fx_cmd(*args, cwd):
    return subprocess.run(
        [sys.executable, "-m", "fx", *args],
        capture_output=True,
        text=True,
        timeout=300,
        cwd=cwd,
        env=dict(os.environ, CI="1"),
    )


def test_the_readme_example_renders_from_python(sparkler):
    effect = effects.build(str(sparkler), {"rate": 900.0}, seed=2)
    assert effect.preset.name == "sparkler" and effect.preset.source == str(sparkler.resolve())
    for _ in range(20):
        effect.scene.advance()
    frame = render.Renderer(96, 72).render(effect.scene, effect.view)
    assert effect.pool("sparks").count > 100 and frame.max() > 150  # bright sparks on screen
    assert np.all(np.isfinite(effect.pool("sparks").state()["pos"]))


def test_the_readme_example_works_with_every_command(sparkler, tmp_path):
    rendered = fx_cmd("render", sparkler.name, "--frames", "6", "--size", "64x48", "--set", "speed=5", cwd=tmp_path)
    assert rendered.returncode == 0, rendered.stderr
    assert (tmp_path / "out" / "sparkler.gif").stat().st_size > 0
    shown = fx_cmd("show", str(sparkler), cwd=tmp_path)
    assert shown.returncode == 0 and shown.stdout.startswith("sparkler: ") and "sparks per second" in shown.stdout
    snap = fx_cmd("snapshot", str(sparkler), "--frame", "3", "-o", "s.npz", cwd=tmp_path)
    assert snap.returncode == 0, snap.stderr
    assert fx.load(tmp_path / "s.npz").meta["preset"] == "sparkler"


@pytest.mark.parametrize(
    "source, message",
    [
        ("import fx\n", r"defines no PRESET = fx.Preset\(...\) \(found None\)"),
        ("PRESET = 3\n", r"defines no PRESET = fx.Preset\(...\) \(found 3\)"),
        ("def broken(:\n", r"failed to load: SyntaxError: .* \(line 1\)"),
        (
            "import fx\n\nraise RuntimeError('no such thing')\n",
            r"failed to load: RuntimeError: no such thing \(line 3\)",
        ),
    ],
)
def test_a_broken_effect_file_is_one_line_naming_it(tmp_path, source, message):
    path = tmp_path / "mine.py"
    path.write_text(source)
    with pytest.raises(fx.ParameterError, match=rf"effect file '.*mine.py' {message}"):
        effects.get(str(path))
    done = fx_cmd("render", str(path), cwd=tmp_path)
    assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1, done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine.py"]


def test_an_edited_effect_file_is_loaded_anew(sparkler):
    first = effects.get(str(sparkler))
    sparkler.write_text(readme_example().replace('summary="a fountain', 'summary="hotter'))
    assert effects.get(str(sparkler)).summary.startswith("hotter") and first.summary.startswith("a fountain")
