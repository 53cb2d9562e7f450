"""fx.launch: Taichi's kernels launched without its per-call argument analysis give the same results,
pick the kernel compiled for each template argument, and leave to Taichi what they do not cover."""

import gc
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import taichi as ti

import effects
from fx import launch
from fx.runtime import kernels_compiled

RUN = Path(__file__).with_name("launch_run.py")


def run_presets(taichi_path: bool) -> tuple[list[str], dict]:
    env = dict(os.environ, FX_TAICHI_LAUNCH="1" if taichi_path else "0")
    out = subprocess.run(
        [sys.executable, str(RUN)], capture_output=True, text=True, timeout=600, cwd=RUN.parent, env=env
    )
    assert out.returncode == 0, out.stderr
    *digests, counts = out.stdout.strip().splitlines()
    return digests, json.loads(counts)


def test_every_preset_steps_and_draws_the_same_bits_through_the_shortcut_as_through_taichi():
    taichi_digests, taichi_counts = run_presets(taichi_path=True)
    shortcut_digests, shortcut_counts = run_presets(taichi_path=False)
    assert len(taichi_digests) == len(effects.names())
    assert shortcut_digests == taichi_digests
    assert taichi_counts == {"shortcut": 0, "taichi": 0}  # not installed: Taichi's own __call__
    # after each kernel's first call per template argument, nearly every launch takes the shortcut
    assert shortcut_counts["shortcut"] > 400
    assert shortcut_counts["shortcut"] > 0.9 * (shortcut_counts["shortcut"] + shortcut_counts["taichi"])


@ti.kernel
def _fill(target: ti.template(), n: ti.i32, value: ti.f32, offsets: ti.types.ndarray()):
    for i in range(n):
        target[i] = value + offsets[i]


@ti.kernel
def _spread(target: ti.template(), rows: ti.types.ndarray(dtype=ti.math.vec3, ndim=1)):
    for i in range(rows.shape[0]):
        target[i] = rows[i][0] + 10.0 * rows[i][1] + 100.0 * rows[i][2]


@ti.kernel
def _total(source: ti.template()) -> ti.f32:
    s = 0.0
    for i in range(source.shape[0]):
        s += source[i]
    return s


@ti.data_oriented
class _Buffer:
    def __init__(self, value: float):
        self.data = ti.field(ti.f32, 4)
        self.value = value

    @ti.kernel
    def fill(self, scale: ti.f32):
        for i in self.data:
            self.data[i] = scale * (i + 1)


def test_each_template_argument_gets_its_own_kernel_and_later_calls_compile_nothing():
    a, b = ti.field(ti.f32, 8), ti.field(ti.f32, 8)
    offsets = np.arange(8, dtype=np.float32)
    before, shortcuts = kernels_compiled(), launch.LAUNCHES["shortcut"]
    _fill(a, 8, 1.0, offsets)
    _fill(b, 4, 2.5, offsets)
    first = kernels_compiled() - before
    for k in range(10):
        _fill(a, 8, float(k), offsets)
        _fill(b, 4, 2.5 * k, offsets + 1)
    assert first == 2 and kernels_compiled() - before == 2
    assert launch.LAUNCHES["shortcut"] - shortcuts == 22
    np.testing.assert_array_equal(a.to_numpy(), 9.0 + offsets)
    np.testing.assert_array_equal(b.to_numpy()[:4], 22.5 + offsets[:4] + 1)
    assert not b.to_numpy()[4:].any()


def test_a_vector_array_keeps_its_rows_and_a_returned_value_comes_back():
    target = ti.field(ti.f32, 3)
    rows = np.array([[1, 2, 3], [4, 5, 6], [7, 8, 9]], np.float32)
    _spread(target, rows)
    _spread(target, rows[::-1].copy())
    np.testing.assert_array_equal(target.to_numpy(), [987.0, 654.0, 321.0])
    assert _total(target) == pytest.approx(1962.0)  # a kernel with a return value: Taichi's own path


def test_wrong_arguments_get_taichis_own_errors():
    a = ti.field(ti.f32, 8)
    offsets = np.zeros(8, np.float32)
    _fill(a, 8, 1.0, offsets)
    with pytest.raises(ti.TaichiRuntimeTypeError):
        _fill(a, 8.5, 1.0, offsets)  # a float for an i32
    with pytest.raises(ValueError, match="Non contiguous"):
        _fill(a, 4, 1.0, np.zeros(16, np.float32)[::2])
    fortran = np.asfortranarray(np.arange(24, dtype=np.float32).reshape(8, 3))  # Taichi copies it in and back
    rows = ti.field(ti.f32, 8)
    _spread(rows, fortran)  # not C-contiguous: Taichi's own path, which reads it by rows all the same
    np.testing.assert_array_equal(rows.to_numpy(), fortran @ np.array([1.0, 10.0, 100.0], np.float32))


def test_an_object_that_dies_takes_its_kernels_entries_with_it():
    # a new object may take the identity of one that died: it must get its own kernel, not the dead one's
    # (Taichi keeps the fields a kernel was compiled for alive itself, so to_numpy's entries stay)
    gc.collect()
    results, held, gone = [], [], []
    for k in range(6):
        start = launch.remembered()
        buffer = _Buffer(k)
        buffer.fill(float(k + 1))
        buffer.fill(float(k + 1))  # the second call takes the shortcut
        held.append(launch.remembered() - start)
        results.append(buffer.data.to_numpy().tolist())
        alive = launch.remembered()
        del buffer
        gc.collect()
        gone.append(alive - launch.remembered())
    assert results == [[(k + 1) * (i + 1) for i in range(4)] for k in range(6)]
    assert held == [1] * 6 and gone == [1] * 6  # one entry while its object lives, none after


def test_an_array_of_another_element_shape_gets_taichis_error_not_a_wrong_stride():
    target = ti.field(ti.f32, 4)
    _spread(target, np.ones((4, 3), np.float32))
    with pytest.raises(ValueError, match="element_shape"):
        _spread(target, np.ones((4, 4), np.float32))


@ti.kernel
def _say(n: ti.i32):
    print("n =", n)


def test_a_printing_kernel_goes_through_taichi_which_waits_for_its_output():
    before = dict(launch.LAUNCHES)
    for n in range(3):
        _say(n)
    assert launch.LAUNCHES["taichi"] - before["taichi"] == 3
    assert launch.LAUNCHES["shortcut"] == before["shortcut"]


@ti.kernel
def _constant(target: ti.template(), c: ti.template()):
    for i in target:
        target[i] = c


@ti.kernel
def _first(target: ti.template(), c: ti.template()):
    for i in target:
        target[i] = c[0]


def test_numpy_scalars_and_named_tuples_as_template_arguments_are_remembered_once():
    import collections

    pair = collections.namedtuple("pair", "a b")
    target = ti.field(ti.f32, 4)
    before = launch.remembered()
    shortcuts = launch.LAUNCHES["shortcut"]
    for _ in range(50):
        _constant(target, np.int64(3))
        _first(target, pair(1.0, 2.0))
    assert launch.remembered() - before == 2  # one kernel each, not one entry a call
    assert launch.LAUNCHES["shortcut"] - shortcuts == 100
    np.testing.assert_array_equal(target.to_numpy(), 1.0)


RESET = """
import numpy as np, taichi as ti, fx
fx.init()
from fx import launch

@ti.kernel
def fill(a: ti.template(), v: ti.f32):
    for i in a:
        a[i] = v

@ti.kernel
def check(v: ti.f32):
    assert v < 1.0

a = ti.field(ti.f32, 4)
fill(a, 2.0); fill(a, 2.0)
ti.reset()
ti.init(arch=ti.cpu, debug=True)
b = ti.field(ti.f32, 4)
fill(b, 3.0); fill(b, 3.0)
print(b.to_numpy().tolist(), launch.LAUNCHES["taichi"], launch.LAUNCHES["shortcut"] >= 4)
check(0.5)
before = launch.LAUNCHES["taichi"]
try:
    check(2.0)
except ti.TaichiAssertionError:
    print("TaichiAssertionError", launch.LAUNCHES["taichi"] - before)
"""


def test_after_a_reset_kernels_compile_for_the_new_runtime_and_taichis_errors_keep_their_types(tmp_path):
    script = tmp_path / "reset_run.py"  # kernels need a source file
    script.write_text(RESET)
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    lines = out.stdout.strip().splitlines()
    assert lines[-2] == "[3.0, 3.0, 3.0, 3.0] 0 True"  # every launch took the shortcut, before and after the reset
    assert (
        lines[-1] == "TaichiAssertionError 0"
    )  # raised from the shortcut's launch (none went to Taichi's), as Taichi raises it
