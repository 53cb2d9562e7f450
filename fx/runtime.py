"""The Taichi runtime: the one place `ti.init` is called.

`fx.init()` is idempotent for the same settings and refuses other settings once the runtime
is up, because a second `ti.init` would silently discard every field already allocated.
Anything that needs Taichi calls `ensure_init()`, which starts the defaults if the user did not.
"""

from __future__ import annotations

import contextlib
import dataclasses
import inspect
import io
import linecache
import os
import sys
import textwrap
import time
import types
import weakref

import taichi as ti

from fx.errors import ParameterError, RuntimeConfigError

ARCHES = ("cpu", "gpu")
PRECISIONS = ("f32", "f64")


@dataclasses.dataclass(frozen=True)
class RuntimeConfig:
    """Parameters of the running Taichi runtime (fixed for the life of the process).

    arch: what the user asked for, "cpu" or "gpu".
    backend: what Taichi gave, e.g. "x64", "arm64", "cuda", "vulkan".
    threads: CPU worker threads the user asked for (None: default_threads()).
    cpu_threads: the worker threads in use on the CPU.
    precision: "f32" or "f64", the float type of every field and kernel.
    seed: the default seed of the counter-based RNG (fx.rng); Taichi's own RNG is never used.
    """

    arch: str
    backend: str
    threads: int | None
    precision: str
    seed: int
    cpu_threads: int = 1

    @property
    def real(self):
        """The Taichi float type of every field: ti.f32 or ti.f64."""
        return ti.f64 if self.precision == "f64" else ti.f32


_current: RuntimeConfig | None = None

# Taichi gives each CPU worker thread one block of a parallel loop: four per core let the OS balance
# uneven blocks and busy cores (the measurements are in the README).
THREADS_PER_CORE = 4
MAX_DEFAULT_THREADS = 64


def default_threads() -> int:
    """CPU worker threads when the user names none: THREADS_PER_CORE per usable core, at most 64."""
    try:
        cores = len(os.sched_getaffinity(0))  # the cores this process may run on (containers, taskset)
    except AttributeError:  # not on Linux
        cores = os.cpu_count() or 1
    return max(1, min(MAX_DEFAULT_THREADS, THREADS_PER_CORE * cores))


def _validate(arch, threads, precision, seed):
    if arch not in ARCHES:
        raise ParameterError(f"arch={arch!r} is not supported; use one of {', '.join(ARCHES)}")
    if precision not in PRECISIONS:
        raise ParameterError(f"precision={precision!r} is not supported; use one of {', '.join(PRECISIONS)}")
    if threads is not None and (isinstance(threads, bool) or not isinstance(threads, int) or threads < 1):
        raise ParameterError(f"threads={threads!r} is not allowed; use a positive integer or None")
    if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**32:
        raise ParameterError(f"seed={seed!r} is not allowed; use an integer in [0, 2**32)")


def init(arch: str = "cpu", threads: int | None = None, precision: str = "f32", seed: int = 0) -> RuntimeConfig:
    """Start the Taichi runtime once per process and return its settings.

    arch="gpu" tries CUDA, then Vulkan, and falls back to the CPU; the backend it got is in the
    returned config and is said on stderr. Calling again with the same settings is a no-op;
    with other settings it raises RuntimeConfigError (restart the process to change them).
    """
    global _current
    _validate(arch, threads, precision, seed)
    wanted = (arch, threads, precision, seed)
    if _current is not None:
        have = (_current.arch, _current.threads, _current.precision, _current.seed)
        if wanted != have:
            raise RuntimeConfigError(
                f"fx is already initialised with arch={_current.arch!r}, threads={_current.threads!r}, "
                f"precision={_current.precision!r}, seed={_current.seed!r}; "
                f"cannot switch to arch={arch!r}, threads={threads!r}, precision={precision!r}, "
                f"seed={seed!r} in the same process"
            )
        return _current

    options = dict(
        default_fp=ti.f64 if precision == "f64" else ti.f32,
        default_ip=ti.i32,
        random_seed=seed,
        log_level=ti.WARN,  # no "[Taichi] Starting on arch=..." chatter on every run
        offline_cache=True,
    )
    cpu_threads = default_threads() if threads is None else threads
    options["cpu_max_num_threads"] = cpu_threads
    # ti.init prints "[Taichi] Starting on arch=..." to stdout unconditionally; stdout belongs to
    # the user's output (tables, piped data), so swallow it and report the backend ourselves.
    target = ti.cpu if arch == "cpu" else pick_gpu()
    with contextlib.redirect_stdout(io.StringIO()):
        ti.init(arch=target or ti.cpu, **options)
    _count_compilations()
    _quick_position_text()
    _quick_sources()
    _quick_frame_lines()
    if os.environ.get("FX_TAICHI_LAUNCH") != "1":  # 1: every launch through Taichi's own path (to compare)
        from fx import launch

        launch.install(_taichi_internals())
    backend = taichi_config().arch.name
    _current = RuntimeConfig(
        arch=arch, backend=backend, threads=threads, precision=precision, seed=seed, cpu_threads=cpu_threads
    )
    if arch == "gpu":
        note = "" if target is not None else " (no CUDA, Vulkan or Metal device found)"
        print(f"fx: running on {backend}{note}", file=sys.stderr)
    return _current


def pick_gpu():
    """The first GPU arch this machine supports (CUDA, then Vulkan, then Metal), or None.

    Probed one by one rather than with ti.gpu, whose probing crashed (SIGSEGV) on a machine
    without a GPU. The C++ probes log to stderr ("libcuda.so lib not found"), which is noise
    here: the outcome is reported in one line by init().
    """
    is_arch_supported = _taichi_internals().is_arch_supported
    with _quiet_stderr():
        for arch in (ti.cuda, ti.vulkan, ti.metal):
            if is_arch_supported(arch):
                return arch
    return None


_COMPILED = {"kernels": 0, "seconds": 0.0}


def kernels_compiled() -> int:
    """How many kernels Taichi has turned from Python into IR in this process (each first call of a
    kernel for a new owner, template or argument type: what a rebuilt or re-tuned scene must not add)."""
    _count_compilations()
    return _COMPILED["kernels"]


def compile_seconds() -> float:
    """Wall time spent in those compilations (Python AST to Taichi IR), s."""
    _count_compilations()
    return _COMPILED["seconds"]


def _count_compilations() -> None:
    """Wrap Taichi's kernel materialisation once, to count it (Taichi has no public counter)."""
    kernel = _taichi_internals().Kernel
    if getattr(kernel.materialize, "fx_counted", False):
        return
    original = kernel.materialize

    def materialize(self, key=None, args=None, arg_features=None):
        new = (key if key is not None else (self.func, 0, self.autodiff_mode)) not in self.compiled_kernels
        start = time.perf_counter()
        try:
            return original(self, key, args, arg_features)
        finally:
            if new:
                _COMPILED["kernels"] += 1
                _COMPILED["seconds"] += time.perf_counter() - start

    materialize.fx_counted = True
    kernel.materialize = materialize


_WRAPPED: dict = {}  # (width, text) -> the lines of a text too long for the shortcut (Taichi sets width alone)


class _QuickWrapper(textwrap.TextWrapper):
    """TextWrapper.wrap with a shortcut for a line that fits: [line without its trailing blanks],
    or [] for a blank one, which is what wrap returns for it (printable text without tabs). A
    longer line is wrapped once per process and remembered: Taichi wraps the same source and caret
    lines again for every node on them and every inlined copy of a function."""

    def wrap(self, text):
        if len(text) <= self.width and text.isprintable() and "\t" not in text:
            stripped = text.rstrip(" ")
            return [stripped] if stripped.strip() else []
        key = (self.width, text)
        if key not in _WRAPPED:
            _WRAPPED[key] = super().wrap(text)
        return list(_WRAPPED[key])


def _quick_position_text() -> None:
    """Taichi writes, for every node of a kernel's Python source it turns into IR, the message a
    compile error there would show (the source line under a caret line), through
    textwrap.TextWrapper: about half of the time a kernel takes to compile in a fresh process.
    The same messages, the short lines (nearly all) without the word-wrapping machinery."""
    _taichi_internals().ast_utils.TextWrapper = _QuickWrapper


def _quick_sources() -> None:
    """Taichi reads a function's source again each time it inlines it into a kernel (inspect's
    getsourcelines, which tokenizes it, then textwrap.fill on each of its lines), and writes each
    node's compile-error message again for every inlined copy: the same text every time in a
    process. Here each is made once: a function's lines per function, a filled line per line, a
    message per node position and source text. The kernels' IR is the same (the offline cache
    still finds them); turning Python into IR takes about a quarter less time."""
    internals = _taichi_internals()
    source = internals.kernel_impl
    if getattr(source.getsourcelines, "fx_remembered", False):
        return
    lines, files, filled, messages = weakref.WeakKeyDictionary(), weakref.WeakKeyDictionary(), {}, {}
    read_lines, read_file, message = source.getsourcelines, source.getsourcefile, internals.Context.get_pos_info

    def getsourcelines(function):
        if function not in lines:
            lines[function] = read_lines(function)
        text, start = lines[function]
        return list(text), start

    def getsourcefile(function):
        if function not in files:
            files[function] = read_file(function)
        return files[function]

    def fill(text, **options):
        key = (text, tuple(sorted(options.items())))
        if key not in filled:
            filled[key] = textwrap.fill(text, **options)
        return filled[key]

    def get_pos_info(context, node):
        body = getattr(node, "body", None)
        key = (
            context.file,
            context.lineno_offset,
            context.indent,
            context.func.func.__name__,
            type(node).__name__,
            node.lineno,
            node.end_lineno,
            node.col_offset,
            node.end_col_offset,
            body[0].lineno if isinstance(body, list) and body else None,
            tuple(context.src[node.lineno - 1 : node.end_lineno]),  # the text it quotes (an edited file differs)
        )
        if key not in messages:
            messages[key] = message(context, node)
        return messages[key]

    getsourcelines.fx_remembered = True
    source.getsourcelines, source.getsourcefile = getsourcelines, getsourcefile
    source.textwrap = types.SimpleNamespace(fill=fill, dedent=textwrap.dedent)  # what kernel_impl calls of it
    internals.Context.get_pos_info = get_pos_info


class _QuickInspect:
    """The inspect module as Taichi's kernel module sees it, but for getframeinfo with one line of
    context, which reads that line from linecache: Taichi calls it for every kernel and function it
    decorates, to tell a class body by its source line, and inspect's own version looks for the
    frame's module among all those loaded first (about 1.5 ms a call here; Taichi's matrix module,
    which it imports on the first compilation of a process, decorates 28 functions)."""

    def __getattr__(self, name):
        return getattr(inspect, name)

    @staticmethod
    def getframeinfo(frame, context=1):
        if context != 1:
            return inspect.getframeinfo(frame, context)
        code = frame.f_code
        line = linecache.getline(code.co_filename, frame.f_lineno, frame.f_globals)
        return inspect.Traceback(
            code.co_filename, frame.f_lineno, code.co_name, [line] if line else None, 0 if line else None
        )


def _quick_frame_lines() -> None:
    """Taichi's kernel module's inspect, the _QuickInspect (installed by init: kernels defined
    before it, such as fx's own at import, take Taichi's path)."""
    internals = _taichi_internals()
    if not isinstance(internals.kernel_impl.inspect, _QuickInspect):
        internals.kernel_impl.inspect = _QuickInspect()


def _taichi_internals():
    """The private Taichi names fx uses, and only here: is_arch_supported (Taichi 1.7.4 has no
    public probe), the Kernel class (its materialisation is what kernels_compiled counts, its call
    what fx.launch shortens), the AST builder's module (its TextWrapper, see _quick_position_text),
    the kernel module and the builder's context class, whose source reading and error messages
    _quick_sources remembers, and the argument types fx.launch reads."""
    from taichi.lang import kernel_impl
    from taichi.lang.ast import ast_transformer_utils
    from taichi.lang.enums import AutodiffMode, Layout
    from taichi.lang.exception import handle_exception_from_cpp
    from taichi.lang.misc import is_arch_supported
    from taichi.lang.util import cook_dtype
    from taichi.types import ndarray_type, primitive_types, template
    from taichi.types.utils import is_signed

    return types.SimpleNamespace(
        is_arch_supported=is_arch_supported,
        Kernel=kernel_impl.Kernel,
        ast_utils=ast_transformer_utils,
        kernel_impl=kernel_impl,
        Context=ast_transformer_utils.ASTTransformerContext,
        # what fx.launch reads of a kernel's arguments
        template=template,
        NdarrayType=ndarray_type.NdarrayType,
        AOS=Layout.AOS,
        NONE=AutodiffMode.NONE,
        real_type_ids=primitive_types.real_type_ids,
        integer_type_ids=primitive_types.integer_type_ids,
        primitive_type_ids=primitive_types.type_ids,
        is_signed=is_signed,
        cook_dtype=cook_dtype,
        handle_exception_from_cpp=handle_exception_from_cpp,
    )


def taichi_config():
    """Taichi's compile configuration once ti.init has run (arch, cpu_max_num_threads, default_fp, ...),
    else None: Taichi's public ti.cfg, read only here."""
    return ti.cfg


@contextlib.contextmanager
def _quiet_stderr():
    """Silence file descriptor 2 (C++ logging included) for the duration."""
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


def ensure_init() -> RuntimeConfig:
    """The running config, starting the defaults (cpu, f32, seed 0) if fx.init() was not called."""
    return _current if _current is not None else init()


def current() -> RuntimeConfig | None:
    """The running config, or None before fx.init()."""
    return _current


def real():
    """The float type of fields and kernels (starts the runtime if needed)."""
    return ensure_init().real


def machine_epsilon() -> float:
    """Unit roundoff of the running precision."""
    return 2.0**-52 if ensure_init().precision == "f64" else 2.0**-23


def finalize() -> None:
    """Finalise Taichi's program if fx started it (it writes the offline cache of the kernels compiled
    in this process); fx.quick_exit's last step."""
    if _current is not None:
        ti.reset()
