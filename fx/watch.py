"""`fx render ... --watch`: a warm process that renders again whenever its parameter file or its effect
file is saved, and says what it did in one line.

A saved TOML re-tunes the built effect (nothing compiles when only values change); a saved effect
file is loaded again as a new module and the effect built anew from it. A file that does not load or
a value the model refuses is one `fx: error:` line; the last good output stays and watching goes on.
"""

import sys
import time
from pathlib import Path

from fx import interrupts
from fx.errors import FxError, ParameterError

POLL_SECONDS = 0.2
SETTLE_SECONDS = 0.05  # a save is read once the file holds still this long: not between truncating and writing


def stamp(path) -> tuple:
    """What changes when a file is saved: its modification time and size ((None, None) while it is gone,
    as when an editor replaces it)."""
    try:
        info = Path(path).stat()
    except OSError:
        return (None, None)
    return (info.st_mtime_ns, info.st_size)


def _wrote(files, seconds: float) -> str:
    where = str(files[0]) if len(files) == 1 else f"{files[0]} ... {Path(files[-1]).name} ({len(files)} files)"
    return f"wrote {where} in {seconds:.2f} s"


def run(spec: str, toml_path, preset, parameters, build, parameters_of, draw) -> int:
    """Render, then again on every save until Ctrl-C. spec: the preset name or effect file; toml_path: the
    --params file or None; build(preset, parameters) -> Effect; parameters_of(preset) -> parameters read
    afresh (the TOML and --set); draw(effect) -> (files, timings)."""
    import effects
    from fx.runtime import kernels_compiled

    watched = ([Path(spec)] if effects.is_file(spec) else []) + ([Path(toml_path)] if toml_path else [])
    if not watched:
        raise ParameterError("--watch needs a file to watch: give --params FILE.toml, or an effect file (.py)")
    stamps = {path: stamp(path) for path in watched}
    start = time.perf_counter()
    effect = build(preset, parameters)
    files, _ = draw(effect)
    names = " and ".join(str(path) for path in watched)
    print(f"{_wrote(files, time.perf_counter() - start)}; watching {names} (Ctrl-C stops)", flush=True)
    gone: set = set()
    try:
        while True:
            time.sleep(POLL_SECONDS)
            now = {path: stamp(path) for path in watched}
            missing = {path for path, seen in now.items() if seen == (None, None)}
            for path in sorted(missing - gone):  # said once, until it is back
                print(f"fx: {path} is gone; waiting for it to come back", file=sys.stderr, flush=True)
            gone = missing
            saved = [path for path in watched if now[path] != stamps[path]]
            if not saved or missing:
                continue
            time.sleep(SETTLE_SECONDS)
            if {path: stamp(path) for path in watched} != now:  # still being written: a later poll reads it
                continue
            stamps.update({path: now[path] for path in saved})
            start, compiled = time.perf_counter(), kernels_compiled()
            try:
                if effects.is_file(spec) and Path(spec) in saved:
                    reloaded = effects.get(spec)
                    effect, preset = build(reloaded, parameters_of(reloaded)), reloaded
                    kernels = kernels_compiled() - compiled
                    what = f"reloaded {spec} ({time.perf_counter() - start:.2f} s, {kernels} kernels compiled)"
                else:
                    what = str(effect.retune(parameters_of(preset)))
                files, _ = draw(effect)
            except FxError as error:
                print(f"fx: error: {error}", file=sys.stderr, flush=True)
                continue
            except Exception as error:  # the effect file's own code failed: one line naming it
                if not effects.is_file(spec):
                    raise
                print(f"fx: error: {effects.failure(spec, error)}", file=sys.stderr, flush=True)
                continue
            print(f"{what}; {_wrote(files, time.perf_counter() - start)}", flush=True)
    except (KeyboardInterrupt, interrupts.Terminated):
        print("fx: stopped watching", file=sys.stderr)
    return 0
