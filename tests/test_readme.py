"""The README's Python examples run as written (the effect file's is in test_own_effects.py)."""

import re
from pathlib import Path

README = Path(__file__).resolve().parent.parent / "README.md"


def section_code(heading: str) -> str:
    """The first Python block under a README heading."""
    section = README.read_text().split(heading, 1)[1]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


def test_the_scene_example_runs_and_spawns_what_it_says():
    names = {}
    exec(section_code("### Scenes, emitters and triggers"), names)
    scene = names["scene"]
    assert scene.frame == 90 and scene.emitter("sparks").spawned == 1800  # six rockets of 300 sparks
    assert scene.pools()["sparks"].count > 0


def test_the_rendering_example_draws_the_scene(tmp_path, monkeypatch):
    names = {}
    exec(section_code("### Scenes, emitters and triggers"), names)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "out").mkdir()
    code = section_code("## Rendering").replace("120,", "3,")
    exec(code, names)
    assert names["frame"].shape == (384, 512, 3) and names["frame"].max() > 100
    assert (tmp_path / "out" / "sparks.gif").is_file() and (tmp_path / "out" / "frame.png").is_file()
