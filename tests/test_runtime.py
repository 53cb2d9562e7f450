"""fx.init: the one ti.init, idempotent, refusing conflicting settings; nothing happens at import."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import fx

ROOT = Path(__file__).resolve().parents[1]


def run_python(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)


def test_init_is_idempotent_for_the_same_settings(runtime):
    assert fx.init(arch="cpu", precision="f32", seed=0) is runtime
    assert runtime.backend in ("x64", "arm64")


def test_init_with_other_settings_is_refused(runtime):
    with pytest.raises(
        fx.RuntimeConfigError, match=r"already initialised with arch='cpu'.*cannot switch to .*precision='f64'"
    ):
        fx.init(precision="f64")
    with pytest.raises(fx.RuntimeConfigError, match=r"threads=2"):
        fx.init(threads=2)


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(arch="tpu"), r"arch='tpu' is not supported; use one of cpu, gpu"),
        (dict(precision="f16"), r"precision='f16' is not supported; use one of f32, f64"),
        (dict(threads=0), r"threads=0 is not allowed; use a positive integer or None"),
        (dict(seed=-1), r"seed=-1 is not allowed"),
    ],
)
def test_init_rejects_unknown_settings(kwargs, message):
    with pytest.raises(fx.ParameterError, match=message):
        fx.init(**kwargs)


def test_import_does_nothing_observable():
    result = run_python(
        "import fx, effects, render, fx.cli\n"
        "assert fx.runtime.current() is None, 'fx.init ran at import'\n"
        "assert fx.runtime.taichi_config() is None, 'ti.init ran at import'\n"
    )
    assert result.returncode == 0, result.stderr
    assert result.stdout == "" and result.stderr == ""


def test_init_prints_nothing_on_cpu_and_says_which_backend_a_gpu_request_got():
    cpu = run_python("import fx; fx.init(threads=1); print(fx.runtime.current().backend)")
    assert cpu.returncode == 0, cpu.stderr
    assert cpu.stdout.strip() in ("x64", "arm64") and cpu.stderr == ""

    gpu = run_python("import fx; print(fx.init(arch='gpu').backend)")
    assert gpu.returncode == 0, gpu.stderr
    backend = gpu.stdout.strip()
    assert f"fx: running on {backend}" in gpu.stderr


def test_default_threads_are_four_per_usable_core_at_most_64():
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    assert fx.runtime.default_threads() == min(64, 4 * cores)
    runtime = fx.runtime.ensure_init()
    assert runtime.cpu_threads == (runtime.threads or fx.runtime.default_threads())
    assert fx.runtime.taichi_config().cpu_max_num_threads == runtime.cpu_threads


def test_the_quick_wrapper_wraps_as_textwrap_does_long_lines_again_and_again():
    import textwrap

    from fx.runtime import _QuickWrapper

    long = "        value = ti.min(ti.max(i0 + di, 0), cw - 1) * some_long_name_of_a_field[src + a * ch + b] + tail"
    texts = ["", "   ", "x = 1", long, " " * 12 + "^" * 90, long + "\t" + long, "short\tline"]
    for text in texts + texts:  # the second time from the memory of the first
        lines = _QuickWrapper(width=80).wrap(text)
        assert lines == textwrap.TextWrapper(width=80).wrap(text)
        lines.append("a caller's change")  # the remembered lines are not the caller's list


PROBE_KERNELS = """
import taichi as ti


@ti.func
def half(x):
    return x * 0.5


@ti.kernel
def good() -> ti.f32:
    return half(1.0) + half(2.0) + half(4.0)


@ti.kernel
def bad() -> ti.f32:
    a = half(1.0) + half(2.0)
    return a + half(a).missing
"""

PROBE_RUN = """
import json, sys
import taichi as ti
from fx import runtime
if sys.argv[1] == "fx":
    runtime.init()
else:  # Taichi as it comes, with the options fx.init passes
    ti.init(arch=ti.cpu, default_fp=ti.f32, default_ip=ti.i32, random_seed=0, offline_cache=True,
            log_level=ti.WARN, cpu_max_num_threads=runtime.default_threads())
import probe_kernels
out = {"good": probe_kernels.good()}
try:
    probe_kernels.bad()
except Exception as error:
    out["error"] = f"{type(error).__name__}: {error}"
print(json.dumps(out))
"""


def test_remembered_sources_give_taichi_s_own_kernels_and_messages(tmp_path):
    """fx.init's shortcuts for Taichi's source reading and error text (_quick_position_text,
    _quick_sources) change nothing Taichi makes: a kernel that Taichi alone compiled into an empty
    offline cache is found there by a process with them (no new file), and a compile error in a
    kernel whose function was inlined before reads the same."""
    (tmp_path / "probe_kernels.py").write_text(PROBE_KERNELS)
    (tmp_path / "probe_run.py").write_text(PROBE_RUN)
    cache = tmp_path / "cache"
    env = dict(
        os.environ, TI_OFFLINE_CACHE_FILE_PATH=str(cache), PYTHONPATH=os.pathsep.join([str(tmp_path), str(ROOT)])
    )
    results, files = [], []
    for mode in ("taichi", "fx"):
        done = subprocess.run(
            [sys.executable, "probe_run.py", mode], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300
        )
        assert done.returncode == 0, done.stderr
        results.append(json.loads(done.stdout.strip().splitlines()[-1]))
        files.append(sorted(p.name for p in cache.rglob("*") if p.is_file()))
    assert results[0] == results[1] and results[0]["good"] == 3.5
    assert "line 18, in bad:\n    return a + half(a).missing\n" in results[0]["error"]
    assert len(files[0]) >= 2 and files[1] == files[0]  # the kernels Taichi wrote, found: none added


def test_fx_render_leaves_its_kernels_in_the_offline_cache(tmp_path):
    """A second `fx render` in a fresh process must find the machine code the first compiled: Taichi
    writes its offline cache as the process ends, which nothing in fx may skip."""
    cache = tmp_path / "cache"
    env = dict(os.environ, TI_OFFLINE_CACHE_FILE_PATH=str(cache), CI="1")
    args = [sys.executable, "-m", "fx", "render", "rain", "--frames", "2", "--size", "32x24", "-o", "r.gif"]
    done = subprocess.run(args, cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.startswith("wrote ") and done.stdout.endswith("30 fps\n")  # flushed before the quick exit
    assert len([p for p in cache.rglob("*") if p.is_file()]) >= 5  # the kernels it compiled, and the index


@pytest.mark.parametrize("unbuffered", ["1", None])
def test_a_reader_that_goes_away_gets_no_traceback(unbuffered):
    """`fx list | head -1`: output with nowhere to go ends the command with status 1 and no traceback,
    whether it is lost as it is printed (unbuffered) or when it is flushed at the end."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    if unbuffered:
        env["PYTHONUNBUFFERED"] = unbuffered
    fx = subprocess.Popen([sys.executable, "-m", "fx", "list"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    fx.stdout.close()  # gone before fx has printed anything (its start-up alone takes a good part of a second)
    code = fx.wait(timeout=120)
    assert fx.stderr.read().decode() == "" and code == 1


def test_a_program_that_calls_the_command_keeps_its_own_exit(tmp_path):
    """fx.cli.run inside another program (its SystemExit caught) leaves that program's status and its
    exit handlers alone: only the `fx` process itself ends quickly."""
    script = (
        "import atexit, sys\n"
        "atexit.register(lambda: print('handler ran'))\n"
        "import fx.cli\n"
        "try:\n"
        "    fx.cli.run(['render', 'rain', '--frames', '0', '-o', 'z.gif'])\n"
        "except SystemExit as stop:\n"
        "    print('caught', stop.code)\n"
        "sys.exit(5)\n"
    )
    done = subprocess.run([sys.executable, "-c", script], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert done.returncode == 5 and done.stdout == "caught 2\nhandler ran\n", (done.stdout, done.stderr)


def test_the_fx_command_exits_with_mains_status(tmp_path):
    """`fx` ends through fx.quick_exit: a refused value is still exit 2 with its one line."""
    args = [sys.executable, "-m", "fx", "render", "rain", "--frames", "0", "-o", "r.gif"]
    done = subprocess.run(args, cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert done.returncode == 2
    assert done.stderr.startswith("fx: error: ") and done.stderr.count("\n") == 1
    assert not (tmp_path / "r.gif").exists()
