"""fx's own effect presets, and your own effect files: each a module that defines PRESET = fx.Preset(...).

import effects
effects.names()                                          # fx's own presets
effect = effects.build("fireworks", {"burst.count": 400}, seed=3)
effect = effects.build("path/to/my_effect.py")           # your own, anywhere on disk
effect.scene.advance(); effect.view                      # what simulates; how it is drawn
"""

import dataclasses
import difflib
import hashlib
import importlib
import importlib.util
import sys
from pathlib import Path

import fx  # noqa: F401  (keeps Taichi's import banner off, as everywhere in fx)
from fx.errors import ParameterError
from fx.preset import Preset

BUILTIN = ("confetti", "dust", "fireworks", "hair", "rain")
HOW_TO_LOAD = "or give the path of your own effect file, a .py that defines PRESET = fx.Preset(...)"


def names() -> list[str]:
    """fx's own preset names, sorted."""
    return sorted(BUILTIN)


def is_file(spec: str) -> bool:
    """Whether a preset spec names a file (it ends in .py or has a folder in it) rather than a preset."""
    return str(spec).endswith(".py") or "/" in str(spec) or "\\" in str(spec)


def get(spec) -> Preset:
    """The Preset a spec names: one of fx's own by name, or the PRESET of an effect file by path."""
    spec = str(spec)
    if is_file(spec):
        return load_file(spec)
    if spec not in BUILTIN:
        close = difflib.get_close_matches(spec.lower(), names(), n=1)  # FIREWORKS and Firework too
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise ParameterError(f"unknown preset {spec!r}{hint} (presets: {', '.join(names())}; {HOW_TO_LOAD})")
    return importlib.import_module(f"effects.{spec}").PRESET


def load_file(path) -> Preset:
    """The PRESET defined by the effect file at `path`, run as a module of its own (again whenever
    the file has changed since it was last loaded)."""
    path = Path(path)
    if path.suffix != ".py":
        raise ParameterError(f"effect file {str(path)!r} must be a Python file (.py)")
    if not path.is_file():
        raise ParameterError(f"effect file {str(path)!r} does not exist")
    source = path.read_bytes()
    digest = hashlib.sha256(source).hexdigest()[:12]
    name = f"fx_effect_{path.stem if path.stem.isidentifier() else 'file'}_{digest}"
    module = sys.modules.get(name) or _run(path, name)
    preset = getattr(module, "PRESET", None)
    if not isinstance(preset, Preset):
        raise ParameterError(f"effect file {str(path)!r} defines no PRESET = fx.Preset(...) (found {preset!r})")
    if preset.source is None:  # the file it came from: the sweep cache keys on its source
        preset = module.PRESET = dataclasses.replace(preset, source=str(path.resolve()))
    return preset


def _run(path: Path, name: str):
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except (Exception, SystemExit) as error:  # the user's code: any error becomes one line naming the file
        del sys.modules[name]
        raise failure(path, error, "failed to load") from None
    return module


def failure(path, error: BaseException, what: str = "failed") -> ParameterError:
    """An error the code of the effect file at `path` raised, as one line naming the file, the error and
    its line there: "effect file 'x.py' failed: NameError: name 'y' is not defined (line 12)"."""
    path = Path(path)
    if isinstance(error, SyntaxError):  # its own text names the file and line already
        text, where = error.msg, f" (line {error.lineno})"
    else:
        text, where = str(error), _line_in(error, path)
    return ParameterError(f"effect file {str(path)!r} {what}: {type(error).__name__}: {text}{where}")


def _line_in(error: Exception, path: Path) -> str:
    """ " (line N)" of the deepest frame of the traceback in the effect file, if any."""
    line, frame = None, error.__traceback__
    while frame is not None:
        if Path(frame.tb_frame.f_code.co_filename).resolve() == path.resolve():
            line = frame.tb_lineno
        frame = frame.tb_next
    return f" (line {line})" if line else ""


def parameters(spec, overrides=None, toml=None, sets=()):
    """A preset's validated parameters: defaults <- TOML tree <- overrides <- --set strings."""
    return get(spec).parameters(overrides, toml, sets)


def build(spec, overrides=None, seed: int = 0, fps: float = 30.0, toml=None, sets=(), integrator=None) -> fx.Effect:
    """A new Effect of a preset or an effect file (integrator: replace the preset's choice)."""
    return get(spec).build(overrides, seed=seed, fps=fps, toml=toml, sets=sets, integrator=integrator)
