"""One sweep job, as it runs on a worker: build the variant's scene, simulate, render, return pixels.

A job is plain data (it is pickled to the worker) and so is its result; errors come back as a
one-line message in the result rather than as an exception, so a failing variant is one failed
cell and never stops the others. The same function runs in this process when there is no cluster.

On a worker, every job runs on one thread that fx owns (`run_on_worker`): Taichi's LLVM context
must only be used from the thread that started it, and a Dask worker with several threads would
otherwise hand jobs to any of them; that thread also runs one job at a time, since one Taichi
runtime launches one kernel at a time. In this process (`render_job`), jobs run in the caller's
thread, the one that started (or will start) the runtime.

Each worker process starts its own Taichi runtime on its first job (fx.init, once per process)
and keeps the effect of its last job (`warm_effect`): a job of the same preset, frame rate and
layout parameters (pool capacities, node counts: those marked field(layout=True)) re-tunes it to
its values and seed (Effect.retune: bit for bit a fresh build, compiling nothing) instead of
building anew; any other job builds, after the kept effect has given its pools back. Its later
jobs share the kernels of the first either way (scenes are shared by structure, renderers by size:
render.renderer_for), so a variant costs its frames, not a compile. `finish_worker` writes a
worker's compiled kernels to Taichi's offline cache before a local cluster closes.
"""

import concurrent.futures
import dataclasses
import os
import socket
import threading
import time

import numpy as np

_LOCK = threading.Lock()
_TAICHI_THREAD: list = []  # the worker's one ThreadPoolExecutor(max_workers=1), made on its first job
_FINISHED: list = []  # set once finish_worker() has ended this process's Taichi runtime
_WARM: list = []  # this process's last effect, [Effect], for the next job to re-tune


@dataclasses.dataclass(frozen=True)
class Job:
    """What to render (parameters of one job).

    key: the cache key. preset: a preset name, or an effect file's absolute path. sets: the
    variant's `--set` strings, applied over `toml` (a TOML tree or None).
    animated: render every one of `frames` frames; else only the state after `frames` frames.
    threads: Taichi CPU threads for the worker's runtime (None: fx.runtime.default_threads()), used on its first job.
    """

    key: str
    preset: str
    sets: tuple[str, ...]
    seed: int
    fps: float
    size: tuple[int, int]
    frames: int
    animated: bool
    toml: dict | None = None
    threads: int | None = None


@dataclasses.dataclass(frozen=True)
class Result:
    """What a job gave: frames (n, H, W, 3) u8 or None, the error line if it failed, its wall time and
    the CPU time its process used meanwhile (seconds; cpu < seconds means it waited for a core), where;
    retuned: whether it re-tuned the process's last effect rather than building one."""

    key: str
    frames: np.ndarray | None
    error: str | None
    seconds: float
    where: str
    cpu: float = 0.0
    retuned: bool = False


def _runtime(threads):
    """This process's Taichi runtime: started on the first job, reused (whatever it is) after."""
    import fx

    current = fx.runtime.current()
    return current if current is not None else fx.init(arch="cpu", threads=threads)


def layout_of(preset, flat: dict) -> tuple:
    """The values of a preset's layout parameters (field(layout=True)) in a flat parameter dict, by
    name, as text (sortable): what two variants must share for one's effect to be re-tuned into the other's."""
    from fx import params

    return tuple((leaf.name, repr(flat[leaf.name])) for leaf in params.leaves(preset.params) if leaf.layout)


def warm_effect(preset, parameters, seed: int, fps: float):
    """(an Effect of these parameters and seed at frame 0, whether it was re-tuned): this process's
    last effect re-tuned when it is of the same preset (the same object: an edited effect file loads
    as another), frame rate and layout, else a new build, which the process keeps instead."""
    from fx.params import as_flat_dict

    kept = _WARM[0] if _WARM else None
    if (
        kept is not None
        and kept.preset is preset
        and kept.fps == fps
        and layout_of(preset, as_flat_dict(kept.params)) == layout_of(preset, as_flat_dict(parameters))
    ):
        kept.retune(parameters, seed=seed)
        return kept, True
    release_warm_effect()
    del kept  # the old pools go back to their arenas before the new ones are taken
    effect = preset.build_from(parameters, seed=seed, fps=fps)
    _WARM.append(effect)
    return effect, False


def kept_effect():
    """The effect this process keeps for its next job, or None."""
    return _WARM[0] if _WARM else None


def release_warm_effect() -> None:
    """Forget the kept effect (its pools go back to their arenas): after an inline sweep, before a reset."""
    _WARM.clear()


def frames_of(job: Job) -> tuple[np.ndarray, bool]:
    """Render a job in this process: ((n, H, W, 3) u8 frames, exactly as render.animate (animated)
    or render.still(frame=frames) would; whether the effect was re-tuned). Raises what building or
    rendering raises, and then keeps no effect."""
    import effects
    from render.renderer import renderer_for

    _runtime(job.threads)
    preset = effects.get(job.preset)
    parameters = preset.parameters(toml=job.toml, sets=job.sets)
    try:
        effect, retuned = warm_effect(preset, parameters, job.seed, job.fps)
        scene, view = effect.scene, effect.view
        renderer = renderer_for(*job.size)
        out = np.empty((job.frames if job.animated else 1, job.size[1], job.size[0], 3), dtype=np.uint8)
        for k in range(job.frames):
            scene.advance()
            if job.animated:
                out[k] = renderer.render(scene, view)
        if not job.animated:
            out[0] = renderer.render(scene, view)
    except BaseException:
        release_warm_effect()
        raise
    return out, retuned


def render_job(job: Job) -> Result:
    """Run one job; any error becomes the result's one-line message (KeyboardInterrupt still stops it)."""
    from fx.errors import FxError

    where = f"{socket.gethostname()}:{os.getpid()}"
    start, cpu = time.perf_counter(), time.process_time()
    frames, error, retuned = None, None, False
    try:
        frames, retuned = frames_of(job)
    except FxError as caught:
        error = str(caught)
    except Exception as caught:  # a bug in one variant must not take the sweep down with it
        error = f"{type(caught).__name__}: {caught}"
    seconds, cpu = time.perf_counter() - start, time.process_time() - cpu
    return Result(job.key, frames, error, seconds, where, cpu, retuned)


def run_on_worker(job: Job) -> Result:
    """render_job on this process's own Taichi thread (the same thread for every job, one at a time)."""
    with _LOCK:
        if _FINISHED:
            return Result(job.key, None, "this worker's Taichi runtime was ended by finish_worker()", 0.0, "")
        if not _TAICHI_THREAD:
            _TAICHI_THREAD.append(concurrent.futures.ThreadPoolExecutor(max_workers=1, thread_name_prefix="fx-taichi"))
    return _TAICHI_THREAD[0].submit(render_job, job).result()


def _end_runtime() -> None:
    import taichi as ti

    if not _FINISHED:
        _FINISHED.append(True)
        release_warm_effect()
        ti.reset()  # finalises the program, which writes the kernels it compiled to the offline cache


def finish_worker() -> bool:
    """End this worker's Taichi runtime so that the kernels it compiled reach Taichi's offline cache.

    Taichi writes that cache only when its program is finalised, at a clean interpreter exit, and a
    Dask worker is stopped without one: without this, every sweep on a local cluster would compile
    every kernel again (about 2-4 s of LLVM per variant). Called on each local worker just before
    the cluster closes; the worker takes no more jobs. Returns whether there was a runtime to end.
    """
    with _LOCK:
        if not _TAICHI_THREAD:
            return False
    _TAICHI_THREAD[0].submit(_end_runtime).result()
    return True
