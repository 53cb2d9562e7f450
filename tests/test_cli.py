"""The fx command as a user types it, in subprocesses: output, exit codes, one-line errors, no stray files."""

import os
import subprocess
import sys
from pathlib import Path

import pytest

FX = [sys.executable, "-m", "fx"]


def fx_cmd(*args, cwd=None):
    env = dict(os.environ, CI="1")
    return subprocess.run([*FX, *args], capture_output=True, text=True, timeout=600, cwd=cwd, env=env)


def test_list_and_show():
    listed = fx_cmd("list")
    assert listed.returncode == 0
    assert [line.split()[0] for line in listed.stdout.splitlines()] == ["confetti", "dust", "fireworks", "hair", "rain"]
    shown = fx_cmd("show", "fireworks")
    assert shown.returncode == 0 and shown.stdout.endswith("\n") and not shown.stdout.endswith("\n\n")
    assert "burst.count" in shown.stdout and "sparks per burst" in shown.stdout and "[1, 5000]" in shown.stdout
    assert "one of classic, gold, ice" in shown.stdout
    assert all(line == line.rstrip() for line in shown.stdout.splitlines())


def test_the_default_output_folder_is_made_only_when_the_file_is_written(tmp_path):
    result = fx_cmd("render", "fireworks", "--frames", "2", "--size", "32x24", "--set", "burst.count=10", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    assert [p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*")] == ["out", "out/fireworks.gif"]


def test_render_frame_k_writes_one_still(tmp_path):
    result = fx_cmd(
        "render",
        "fireworks",
        "--frame",
        "30",
        "--size",
        "64x48",
        "--set",
        "burst.count=10",
        "-o",
        "x.png",
        cwd=tmp_path,
    )
    assert result.returncode == 0, result.stderr
    assert [p.name for p in tmp_path.iterdir()] == ["x.png"] and "frame 30" in result.stdout
    default = fx_cmd("render", "rain", "--frame", "5", "--size", "32x24", cwd=tmp_path)
    assert default.returncode == 0 and (tmp_path / "out" / "rain-frame5.png").is_file()


def test_render_writes_a_gif(tmp_path):
    out = tmp_path / "fw.gif"
    result = fx_cmd(
        "render",
        "fireworks",
        "--frames",
        "4",
        "--size",
        "64x48",
        "--set",
        "burst.count=30",
        "-o",
        str(out),
        "--verbose",
    )
    assert result.returncode == 0, result.stderr
    assert out.stat().st_size > 0 and "wrote" in result.stdout and "simulate" in result.stdout
    assert [p.name for p in tmp_path.iterdir()] == ["fw.gif"]  # no temporaries left


@pytest.mark.parametrize(
    "args, message",
    [
        (["render", "firework"], "unknown preset 'firework'; did you mean 'fireworks'?"),
        (["render", "FIREWORKS"], "unknown preset 'FIREWORKS'; did you mean 'fireworks'?"),
        (["render", "firework"], "or give the path of your own effect file"),
        (["render", "missing.py"], "effect file 'missing.py' does not exist"),
        (["render", "fireworks", "--frame", "3", "-o", "x.gif"], "--frame writes one PNG still; -o 'x.gif' is not"),
        (["render", "fireworks", "--frame", "3", "--frames", "4"], "not allowed with argument"),
        (["render", "fireworks", "--fram", "3"], "unrecognized arguments: --fram"),
        (["render", "fireworks", "--verb"], "unrecognized arguments: --verb"),
        (
            ["render", "fireworks", "--set", "burst.cout=3"],
            "unknown parameter 'burst.cout'; did you mean 'burst.count'?",
        ),
        (["render", "fireworks", "--set", "burst.count=abc"], "burst.count=abc: input should be a valid integer"),
        (["render", "fireworks", "--set", "spark.hot=1e400"], "spark.hot=1e400 is not allowed; use a finite number"),
        (["render", "fireworks", "--set", "burst.count=-1"], "greater than or equal to 1"),
        (["render", "fireworks", "--set", "launch.speed=nan"], "launch.speed=nan is not allowed; use a finite number"),
        (["render", "fireworks", "--frames", "0"], "--frames 0 is out of range"),
        (["render", "fireworks", "--fps", "-5"], "--fps=-5.0 is out of range"),
        (["render", "fireworks", "--size", "0x10"], "argument --size: '0x10' is out of range"),
        (["render", "fireworks", "--size", "big"], "argument --size: 'big' is not allowed; use WIDTHxHEIGHT"),
        (["render", "fireworks", "--params", "missing.toml"], "parameter file 'missing.toml' does not exist"),
        (["render", "fireworks", "-o", "nowhere/x.gif"], "output folder 'nowhere' does not exist"),
        (["render", "fireworks", "-o", "x.avi"], "unknown extension '.avi'"),
        (["render", "fireworks", "-o", ".gif"], "output '.gif' has no name before its extension; give one"),
        (["render", "fireworks", "--params", "."], "parameter file '.' is a folder; give a .toml file"),
        ([], "required: COMMAND; one of list, show, render, snapshot, diff, sweep, bench, studio"),
        (["render", "fireworks", "--size", "641x481", "-o", "x.mp4"], "size 641x481 is not allowed for MP4"),
        (["render", "fireworks", "-o", "."], "output '.' is a folder; give a file name such as 'out.gif'"),
        (["snapshot", "fireworks", "--frame", "1", "-o", "."], "output '.' is a folder; give a file name such as"),
        (["sweep", "fireworks", "--set", "burst.count=10,20", "-o", "."], "output '.' is a folder; give a file"),
        (["render", "fireworks", "-o", "x.mp4", "--size", "511x384", "--frame", "3"], "--frame writes one PNG still"),
        (["show", "rian"], "unknown preset 'rian'"),
        (["render", "fireworks", "--set", "burst.patterns=[]"], "burst.patterns=[]: list should have at least 1 item"),
        (["render", "fireworks", "--set", "burst.count=true"], "burst.count=true: input should be a valid integer"),
        (["render", "fireworks", "-o", ""], "-o '' is not allowed"),
        (
            ["render", "hair", "--set", "strands.solver=springs", "--integrator", "euler", "--frames", "1"],
            "euler has no stable step for this scene",
        ),
        (["render", "hair", "--integrator", "rk4", "--frames", "1"], "is not allowed with strands.solver='ftl'"),
        (["render", "dust", "--integrator", "exponential", "--frames", "1"], "Exponential is exact only for"),
        (["render", "fireworks", "--set", "launch.speed=inf"], "launch.speed=inf is not allowed; use a finite number"),
        (["render", "fireworks", "--fps", "nan"], "--fps=nan is out of range"),
        (["render", "fireworks", "--size", "-64x48"], "write a value that starts with '-' as --option=value"),
        (["render", "fireworks", "--size=-64x48"], "argument --size: '-64x48' is out of range"),
        (["render", "fireworks", "--frames", "abc"], "argument --frames: 'abc' is not a whole number; write one such"),
        (["render", "fireworks", "--frames", "1e9"], "argument --frames: '1e9' is not a whole number"),
        (["render", "fireworks", "--fps", "fast"], "argument --fps: 'fast' is not a number; write one such as 30"),
        (["render", "fireworks", "--seed", "abc"], "argument --seed: 'abc' is not a whole number"),
        (["render", "fireworks", "--seed", "-1"], "--seed=-1 is not allowed"),
        (["snapshot", "fireworks", "--frame", "-1"], "--frame -1 is out of range"),
        (["snapshot", "fireworks", "--frame", "2", "-o", "x.gif"], "snapshot file 'x.gif' must end in .npz"),
        (["snapshot", "fireworks", "--frame", "2", "--set", "burst.cont=2"], "did you mean 'burst.count'?"),
        (["snapshot", "fireworks"], "the following arguments are required: --frame"),
        (["diff", "a.npz", "b.npz"], "snapshot file 'a.npz' does not exist"),
        (["diff", "a.npz", "b.npz", "--atol", "-1"], "--atol=-1.0 is out of range"),
    ],
)
def test_bad_input_gets_one_line_exit_2_and_no_file(tmp_path, args, message):
    result = fx_cmd(*args, cwd=tmp_path)
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("fx: error:") and message in lines[0], result.stderr
    assert "Traceback" not in result.stderr
    assert list(Path(tmp_path).rglob("*")) == []  # nothing written: no file, no temporary, not even out/


def test_snapshot_then_diff(tmp_path):
    def snapshot(name, *extra):
        result = fx_cmd(
            "snapshot", "fireworks", "--frame", "3", "--set", "burst.count=20", *extra, "-o", name, cwd=tmp_path
        )
        assert result.returncode == 0, result.stderr
        assert f"wrote {name}: fireworks at frame 3" in result.stdout

    snapshot("a.npz")
    snapshot("b.npz")
    snapshot("c.npz", "--seed", "5")
    same = fx_cmd("diff", "a.npz", "b.npz", cwd=tmp_path)
    assert same.returncode == 0 and "equal (bit for bit" in same.stdout
    other = fx_cmd("diff", "c.npz", "a.npz", cwd=tmp_path)
    assert other.returncode == 1 and "differ" in other.stdout and "note: seed: 5 in a, 0 in b" in other.stdout
    assert "rockets  pos" in other.stdout
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.npz", "b.npz", "c.npz"]
