"""Faults and nothing lost: Ctrl-C and SIGTERM mid-render, memory refused up front, interrupted
PNG sequences, unreadable inputs, MP4 without its extra, a full pool reported once."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import fx
from fx import files, memory
from fx.errors import CapacityError, OutputError
from render import writers

FX = [sys.executable, "-m", "fx"]


def fx_cmd(*args, cwd):
    return subprocess.run(
        [*FX, *args], capture_output=True, text=True, timeout=600, cwd=cwd, env=dict(os.environ, CI="1")
    )


def test_a_signal_mid_render_keeps_the_old_file_and_leaves_no_temporaries(tmp_path):
    runs = {}
    for signum in (signal.SIGINT, signal.SIGTERM):  # side by side, each in its own folder
        folder = tmp_path / signum.name
        folder.mkdir()
        (folder / "show.gif").write_bytes(b"the user's old render")
        # long enough to be still simulating when the signal comes (about 1 ms a frame at 32x24)
        runs[signum] = (
            folder,
            subprocess.Popen(
                [*FX, "render", "rain", "--frames", "100000", "--size", "32x24", "-o", "show.gif"],
                cwd=folder,
                stdout=subprocess.PIPE,
                stderr=subprocess.PIPE,
                text=True,
                env=dict(os.environ, CI="1"),
            ),
        )
    time.sleep(10.0)  # start-up (imports, fx.init, build) is over: the frames are being made
    for signum, (_, process) in runs.items():
        assert process.poll() is None, process.communicate()
        process.send_signal(signum)
    for signum, (_, process) in runs.items():
        _, stderr = process.communicate(timeout=120)
        code, word = (130, "interrupted") if signum == signal.SIGINT else (143, "terminated")
        assert process.returncode == code, stderr
        assert stderr.strip().splitlines() == [f"fx: {word}; nothing was written"]
        assert (folder / "show.gif").read_bytes() == b"the user's old render"
        assert [p.name for p in folder.iterdir()] == ["show.gif"]


def test_an_interrupted_png_sequence_leaves_the_old_one_whole(tmp_path, monkeypatch):
    target = tmp_path / "f.png"
    old = writers.write(target, np.zeros((4, 8, 8, 3), np.uint8), 30)
    before = {p.name: p.read_bytes() for p in old}
    real_write, calls = writers.write_png, []

    def write_then_stop(path, frame):
        calls.append(path)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real_write(path, frame)

    monkeypatch.setattr(writers, "write_png", write_then_stop)
    with pytest.raises(KeyboardInterrupt):
        writers.write(target, np.full((6, 8, 8, 3), 200, np.uint8), 30)
    assert {p.name: p.read_bytes() for p in tmp_path.iterdir()} == before


def test_memory_that_is_not_there_is_refused_up_front_with_the_estimate(tmp_path, monkeypatch):
    result = fx_cmd("render", "fireworks", "--frames", "100000", "--size", "4096x4096", "-o", "x.gif", cwd=tmp_path)
    assert result.returncode == 2
    assert "100000 frames of 4096x4096 would need about 5.03 TB of memory, but" in result.stderr
    assert list(tmp_path.iterdir()) == []
    monkeypatch.setattr(memory, "available", lambda: 50e6)  # a 50 MB machine, on which nothing was allocated yet
    monkeypatch.setattr(memory, "_reserved", 0)
    with pytest.raises(
        CapacityError,
        match=r"a pool of 1,000,000 particles \('big'\) would need about 98 MB of "
        r"memory, but 50 MB is available; use a smaller capacity",
    ):
        fx.Particles(1_000_000, name="big")


def test_unreadable_or_invalid_parameter_files_name_the_file_and_line(tmp_path):
    (tmp_path / "bad.toml").write_text("[burst]\ncount = 400\npalette = gold\n")
    result = fx_cmd("render", "fireworks", "--params", "bad.toml", cwd=tmp_path)
    assert result.returncode == 2 and "parameter file 'bad.toml' is not valid TOML" in result.stderr
    assert "line 3" in result.stderr and len(result.stderr.strip().splitlines()) == 1
    (tmp_path / "folder.toml").mkdir()
    result = fx_cmd("render", "fireworks", "--params", "folder.toml", cwd=tmp_path)
    assert result.returncode == 2 and "parameter file 'folder.toml' is a folder; give a .toml file" in result.stderr
    (tmp_path / "wrong.toml").write_text("[burst]\ncount = 'many'\n")
    result = fx_cmd("render", "fireworks", "--params", "wrong.toml", cwd=tmp_path)
    assert result.returncode == 2 and "burst.count='many' in parameter file 'wrong.toml', line 2:" in result.stderr
    (tmp_path / "wrong.toml").write_text("# a look\n[ spark ]\nlife = 2.0\n\n[burst]  # its bursts\ncount = 0\n")
    result = fx_cmd("render", "fireworks", "--params", "wrong.toml", cwd=tmp_path)
    assert result.returncode == 2 and "burst.count=0 in parameter file 'wrong.toml', line 6:" in result.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.toml", "folder.toml", "wrong.toml"]


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write into any folder")
def test_an_unwritable_output_folder_is_refused(tmp_path):
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o500)
    with pytest.raises(OutputError, match="is not writable"):
        writers.check_output(locked / "x.gif")


def test_an_output_folder_that_is_a_file_or_missing_is_refused(tmp_path):
    (tmp_path / "file").write_text("")
    with pytest.raises(OutputError, match=r"output folder '.*file' is a file, not a folder"):
        writers.check_output(tmp_path / "file" / "x.gif")
    with pytest.raises(OutputError, match="does not exist"):
        writers.check_output(tmp_path / "missing" / "x.gif")


def test_a_folder_given_as_the_output_is_named_as_a_folder(tmp_path):
    with pytest.raises(OutputError, match=r"output '.*' is a folder; give a file name such as '.*out.gif'"):
        writers.check_output(tmp_path)  # not "unknown extension": a folder's name has none to speak of


def test_a_folder_that_refuses_files_is_refused_before_any_work(tmp_path, monkeypatch):
    # root passes os.access everywhere, and /proc refuses files that its permission bits allow:
    # the check makes a file to know
    def refused(*args, **kwargs):
        raise PermissionError(13, "Permission denied")

    monkeypatch.setattr(files.tempfile, "TemporaryFile", refused)
    with pytest.raises(OutputError, match=r"output folder '.*' is not writable; choose another -o path"):
        writers.check_output(tmp_path / "x.gif")


@pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="a Linux /proc")
def test_proc_is_refused_up_front_even_for_root():
    with pytest.raises(OutputError, match=r"output folder '/proc' is not writable"):
        writers.check_output("/proc/x.gif")


def test_the_check_leaves_nothing_in_a_folder_it_can_write(tmp_path):
    assert writers.check_output(tmp_path / "x.gif") == "gif"
    assert list(tmp_path.iterdir()) == []  # its probe had no name, or was removed


def test_a_write_that_fails_midway_is_one_error_and_leaves_nothing(tmp_path, monkeypatch):
    (tmp_path / "x.gif").write_bytes(b"the user's earlier file")

    def full(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(writers, "write_gif", full)
    frames = np.zeros((2, 8, 8, 3), np.uint8)
    with pytest.raises(OutputError, match=r"could not write '.*x.gif': No space left on device; nothing was written"):
        writers.write(tmp_path / "x.gif", frames, 30.0)
    assert [p.name for p in tmp_path.iterdir()] == ["x.gif"]  # no temporary left, the old file whole
    assert (tmp_path / "x.gif").read_bytes() == b"the user's earlier file"


def test_mp4_without_its_extra_says_how_to_get_it(monkeypatch):
    monkeypatch.setitem(sys.modules, "imageio_ffmpeg", None)  # import fails as if not installed
    with pytest.raises(OutputError, match=r"MP4 output needs the mp4 extra: pip install 'fx\[mp4\]'"):
        writers.check_output("out/x.mp4")


def test_a_full_pool_is_reported_once_per_run(tmp_path):
    # 8 rockets every 0.06 s that burn 5 s trail ~40,000 sparks: far beyond the trail pool's 4,000
    result = fx_cmd(
        "render",
        "fireworks",
        "--set",
        "launch.count=8",
        "--set",
        "launch.interval=0.06",
        "--set",
        "launch.fuse=5",
        "--set",
        "launch.salvos=100",
        "--frames",
        "40",
        "--size",
        "32x24",
        "-o",
        "f.gif",
        cwd=tmp_path,
    )
    assert result.returncode == 0, result.stderr
    notes = [line for line in result.stderr.splitlines() if "not spawned" in line]
    assert len(notes) == 1 and notes[0].startswith("fx: note: ") and "because a pool was full" in notes[0]
    assert int(notes[0].split()[2]) > 1000
