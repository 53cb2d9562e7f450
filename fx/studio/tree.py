"""A preset's parameter model as the studio's controls, and the current values as the command line
and the TOML file that reproduce them.

Controls are grouped by section (the first part of a dotted name). A number gets a slider over its
range (logarithmic when the range spans two decades or more above zero) and a number box that takes
any value, so a value outside the slider's reach is still typed and checked by the model.
"""

import math
import shlex

from fx import params as parameter_trees

SLIDER_STEPS = 1000  # positions of a float slider over its range
LOG_SPAN = 100.0  # a range from low > 0 to at least LOG_SPAN x low gets a logarithmic slider
ZERO_SPAN = 1000.0  # a float range from 0 to LOG_SPAN x its default or more: logarithmic above a small floor


def _slider(leaf) -> dict:
    """The slider's reach, scale and step for a numeric leaf (its range closed where it is open). A float
    range [0, high] wide against its default (a stiffness up to 1e5 whose default is 2) is logarithmic
    from default / 100, with its first position meaning 0 ("zero": that floor)."""
    low = 0.0 if leaf.low is None else float(leaf.low)
    high = float(leaf.high) if leaf.high is not None else max(4.0 * abs(float(leaf.default)), low + 1.0)
    log = low > 0.0 and high / low >= LOG_SPAN
    default = abs(float(leaf.default))
    if leaf.kind is float and low == 0.0 and not leaf.low_open and default > 0 and high / default >= ZERO_SPAN:
        return {"min": default / LOG_SPAN, "max": high, "step": 0.0, "log": True, "zero": True}
    if leaf.kind is int:
        return {"min": int(math.ceil(low)), "max": int(math.floor(high)), "step": 1, "log": log}
    if leaf.low_open and not log:
        low += (high - low) / SLIDER_STEPS  # an open end: the slider stops one step short of it
    step = (high - low) / SLIDER_STEPS
    return {"min": low, "max": high, "step": float(f"{step:.1g}"), "log": log}


def control(leaf) -> dict:
    """One leaf as the JSON the page builds its control from."""
    out = {
        "name": leaf.name,
        "label": leaf.name.split(".", 1)[-1],
        "help": leaf.help,
        "unit": leaf.unit,
        "default": leaf.default,
        "range": leaf.span,
        "layout": leaf.layout,
        "applies_when": list(leaf.applies_when) if leaf.applies_when else None,  # else always read
    }
    if leaf.choices:
        out.update(kind="choices" if leaf.is_list else "choice", choices=list(leaf.choices))
        out["min_length"] = leaf.min_length or 0
    elif leaf.kind in (int, float):
        out.update(kind="int" if leaf.kind is int else "float", **_slider(leaf))
    else:
        out["kind"] = "text"
    return out


def sections(model_cls) -> list:
    """The controls of a parameter model, grouped: [{"name": section, "controls": [...]}, ...] in
    the model's order."""
    groups: dict = {}
    for leaf in parameter_trees.leaves(model_cls):
        section = leaf.name.split(".", 1)[0] if "." in leaf.name else "general"
        groups.setdefault(section, []).append(control(leaf))
    return [{"name": name, "controls": controls} for name, controls in groups.items()]


def leaf_of(model_cls, key: str | None) -> str | None:
    """The leaf a validation error's key is about ("burst.patterns.0" -> "burst.patterns")."""
    if key is None:
        return None
    names = [leaf.name for leaf in parameter_trees.leaves(model_cls)]
    matches = [name for name in names if key == name or key.startswith(name + ".")]
    return max(matches, key=len) if matches else None


def changed(model_cls, values: dict) -> dict:
    """The values that differ from the model's defaults, by dotted name."""
    defaults = {leaf.name: leaf.default for leaf in parameter_trees.leaves(model_cls)}
    return {key: value for key, value in values.items() if key in defaults and defaults[key] != value}


def toml_value(value) -> str:
    """A value as a TOML literal: 400, 0.55, "gold", ["peony", "ring"]."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return repr(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(toml_value(item) for item in value) + "]"
    return '"' + str(value).replace("\\", "\\\\").replace('"', '\\"') + '"'


def toml(values: dict) -> str:
    """Every value as a parameter file for `fx render --params`, a table per section."""
    tables: dict = {}
    for key, value in values.items():
        section, _, name = key.rpartition(".")
        tables.setdefault(section, []).append(f"{name} = {toml_value(value)}")
    blocks = [("" if not section else f"[{section}]\n") + "\n".join(lines) for section, lines in tables.items()]
    return "\n\n".join(blocks) + "\n"


def set_value(value) -> str:
    """A value as `--set` reads it: a TOML literal, or a plain word when it reads back as the same string
    (burst.palette=gold rather than burst.palette="gold")."""
    literal = toml_value(value)
    if isinstance(value, str) and parameter_trees.parse_value(value) == value:
        return value
    return literal


def command(preset: str, model_cls, values: dict, seed: int, frames: int, default_frames: int, fps: float) -> str:
    """The `fx render` line that renders these values: a --set for each value off its default."""
    words = ["fx", "render", preset]
    for key, value in changed(model_cls, values).items():
        words += ["--set", f"{key}={set_value(value)}"]
    if frames != default_frames:
        words += ["--frames", str(frames)]
    if fps != 30.0:
        words += ["--fps", f"{fps:g}"]
    if seed != 0:
        words += ["--seed", str(seed)]
    return " ".join(shlex.quote(word) for word in words)
