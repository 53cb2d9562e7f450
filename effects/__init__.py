"""Effect presets: one module per preset, each a parameter model and a pure build function.

    import effects
    effects.names()                                    # the presets
    scene = effects.build("fireworks", {"burst.count": 400}, seed=3)
"""

import importlib

import fx  # noqa: F401  (keeps Taichi's import banner off, as everywhere in fx)
from fx import params as parameter_trees
from fx.errors import ParameterError

# name -> (module, one-line description)
_PRESETS = {
    "fireworks": ("effects.fireworks", "rockets with spark trails bursting into peony, ring, willow and crossette"),
    "confetti": ("effects.confetti", "cannon bursts of tumbling, fluttering flakes that settle on the floor"),
    "dust": ("effects.dust", "motes drifting in slow curl-noise air through a shaft of light"),
    "hair": ("effects.hair", "strands on a swaying, turning head: stretch and bend springs, head collision"),
    "rain": ("effects.rain", "streaking drops at terminal velocity in gusting wind, splashing on the ground"),
}


def names() -> list[str]:
    """Registered preset names, sorted."""
    return sorted(_PRESETS)


def describe(name: str) -> str:
    return _PRESETS[_known(name)][1]


def _known(name: str) -> str:
    if name not in _PRESETS:
        import difflib

        close = difflib.get_close_matches(name, names(), n=1)
        hint = f"; did you mean {close[0]!r}?" if close else ""
        raise ParameterError(f"unknown preset {name!r}{hint} (presets: {', '.join(names())})")
    return name


def module(name: str):
    return importlib.import_module(_PRESETS[_known(name)][0])


def model(name: str):
    """The preset's parameter model class."""
    return next(v for k, v in vars(module(name)).items() if k.endswith("Params") and k[:-6].lower() == name)


def parameters(name: str, overrides=None, toml=None, sets=()):
    """The preset's validated parameters: defaults <- TOML tree <- overrides <- --set strings."""
    return parameter_trees.build(model(name), overrides, toml, sets)


def build(name: str, overrides=None, seed: int = 0, fps: float = 30.0, toml=None, sets=(), integrator=None):
    """The preset's scene, ready for render.animate (integrator: replace the preset's choice)."""
    return build_from(name, parameters(name, overrides, toml, sets), seed=seed, fps=fps, integrator=integrator)


def build_from(name: str, params, seed: int = 0, fps: float = 30.0, integrator=None):
    """The preset's scene from validated parameters, with its meta (preset, parameters, seed)
    recorded for snapshots."""
    scene = module(name).build(params, seed=seed, fps=fps, integrator=integrator)
    scene.meta = {"preset": name, "parameters": params.model_dump(mode="json"), "seed": seed}
    return scene


def default_frames(name: str) -> int:
    return getattr(module(name), "DEFAULT_FRAMES", 90)
