"""Parameter trees: preset parameters as frozen pydantic models, overridden by TOML files and
`--set a.b=c` strings, validated with one clear error line.

Every leaf field declares its unit and range in the model (Field(description=..., ge=..., le=...,
json_schema_extra={"unit": ...})), so `fx show` can print the tree and errors can say what is allowed.
"""

import dataclasses
import difflib
import math
import re
import typing
from pathlib import Path

import pydantic
import tomllib

from fx.errors import ParameterError


class Params(pydantic.BaseModel):
    """Base of preset parameter models (parameters: frozen, strict about unknown keys)."""

    model_config = pydantic.ConfigDict(extra="forbid", frozen=True, validate_default=True, strict=True)


FLAGS = ("layout", "view", "after_preroll")  # a leaf's yes-or-no properties (see field)


def field(
    default,
    help: str,
    unit: str = "",
    ge=None,
    le=None,
    gt=None,
    min_length=None,
    layout: bool = False,
    view: bool = False,
    after_preroll: bool = False,
    applies_when: tuple | None = None,
):
    """A documented leaf parameter. layout: it sets how the scene is laid out (pool capacities, node
    counts), so a re-tune re-allocates the pools; the others are values that re-tune in place.
    view: it changes only how the scene is drawn, never the scene (its builder and its frames do not
    read it), so a re-tune of view parameters alone keeps a pre-rolled scene's frame 0 instead of
    simulating the pre-roll again (tests/test_retune.py checks every one against a fresh build).
    after_preroll: it acts only from frame 0 on (a driver's motion, which is at rest before), so the
    pre-roll does not read it: a re-tune of these and view parameters alone builds the scene with the
    new values and restores the pre-rolled frame 0 into it (checked the same way). The builder of such a
    scene must read nothing of its pre-rolled state (what Scene(..., prewarm=) has simulated when it
    returns): on that re-tune every Scene the builder makes skips its pre-roll until the restore.
    applies_when: (name, value): the parameter is read only while its section's parameter `name` has
    that value (the springs solver's stiffness); the studio greys it out otherwise."""
    extra = {"unit": unit, **{flag: bool(value) for flag, value in zip(FLAGS, (layout, view, after_preroll))}}
    if applies_when is not None:
        extra["applies_when"] = list(applies_when)
    return pydantic.Field(
        default, description=help, ge=ge, le=le, gt=gt, min_length=min_length, json_schema_extra=extra
    )


@dataclasses.dataclass(frozen=True)
class Leaf:
    """One leaf parameter of a model: its dotted name, type (int, float, str, bool), default, unit,
    help, numeric range (low/high, each open or closed, None = unbounded) and, for Literal types,
    the allowed choices (is_list: a list of them, at least min_length long)."""

    name: str
    kind: type
    default: object
    unit: str
    help: str
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple = ()
    is_list: bool = False
    min_length: int | None = None
    layout: bool = False
    view: bool = False
    after_preroll: bool = False
    applies_when: tuple | None = None  # (dotted name, value) while which the parameter is read

    @property
    def span(self) -> str:
        """The allowed values in words: "[1, 5000]", "(0.05, 10.0]", "one of a, b", "a list from a, b"."""
        if self.choices:
            return f"{'a list from' if self.is_list else 'one of'} {', '.join(map(str, self.choices))}"
        if self.low is None and self.high is None:
            return ""
        left = f"{'(' if self.low_open or self.low is None else '['}{'-inf' if self.low is None else self.low}"
        right = f"{'inf' if self.high is None else self.high}{')' if self.high_open or self.high is None else ']'}"
        return f"{left}, {right}"


def leaves(model_cls, prefix: str = "") -> list:
    """Every leaf of a model class as a Leaf, depth first."""
    out = []
    for name, info in model_cls.model_fields.items():
        key = f"{prefix}{name}"
        annotation = info.annotation
        if isinstance(annotation, type) and issubclass(annotation, Params):
            out += leaves(annotation, key + ".")
            continue
        bounds = {}
        for meta in info.metadata:
            for attr in ("ge", "gt", "le", "lt", "min_length"):
                if getattr(meta, attr, None) is not None:
                    bounds[attr] = getattr(meta, attr)
        args = typing.get_args(annotation)
        is_list = typing.get_origin(annotation) is list
        literal = args[0] if is_list and args else annotation
        choices = typing.get_args(literal) if typing.get_origin(literal) is typing.Literal else ()
        kind = type(choices[0]) if choices else annotation
        when = (info.json_schema_extra or {}).get("applies_when")
        out.append(
            Leaf(
                name=key,
                kind=kind,
                default=info.default,
                unit=(info.json_schema_extra or {}).get("unit", ""),
                help=info.description or "",
                low=bounds.get("ge", bounds.get("gt")),
                high=bounds.get("le", bounds.get("lt")),
                low_open="gt" in bounds,
                high_open="lt" in bounds,
                choices=choices,
                is_list=is_list,
                min_length=bounds.get("min_length"),
                **{flag: bool((info.json_schema_extra or {}).get(flag, False)) for flag in FLAGS},
                applies_when=(f"{prefix}{when[0]}", when[1]) if when else None,
            )
        )
    return out


def rows(model_cls):
    """(name, default, unit, range, help) for every leaf of a model class, depth first."""
    return [(leaf.name, leaf.default, leaf.unit, leaf.span, leaf.help) for leaf in leaves(model_cls)]


def _leaf_names(model_cls):
    return [row[0] for row in rows(model_cls)]


def parse_value(text: str):
    """A --set value: a TOML literal if it parses (numbers, booleans, strings, lists), else the text."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def parse_list(text: str) -> list:
    """A --set value of a list parameter: a TOML list (["peony", "ring"]), or words split at commas,
    each a TOML literal if it parses (peony,ring, "peony,ring" and [peony, ring] alike); one value
    alone is a list of it."""
    value = parse_value(text)
    if isinstance(value, list):
        return value
    if not isinstance(value, str):
        return [value]
    inner = value[1:-1] if value.startswith("[") and value.endswith("]") else value
    return [parse_value(word.strip()) for word in inner.split(",") if word.strip()]


def _nested(flat: dict) -> dict:
    tree: dict = {}
    for key, value in flat.items():
        node = tree
        parts = key.split(".")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise ParameterError(f"parameter {key!r} sets inside {part!r}, which is a value")
        node[parts[-1]] = value
    return tree


def _merge(base: dict, extra: dict) -> dict:
    out = dict(base)
    for key, value in extra.items():
        out[key] = _merge(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
    return out


def flatten(tree: dict, prefix: str = "") -> dict:
    """{"burst": {"count": 3}} -> {"burst.count": 3}."""
    out = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            out.update(flatten(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


class TomlTree(dict):
    """A parameter tree read from a TOML file, which remembers the file and the line of each dotted
    name (errors name both)."""

    def __init__(self, tree: dict, path: Path, text: str = ""):
        super().__init__(tree)
        self.path = path
        self.lines = _key_lines(text)

    def where(self, key: str) -> str:
        """ " in parameter file 'p.toml', line 3": where `key` was set."""
        line = self.lines.get(key)
        return f" in parameter file {str(self.path)!r}" + (f", line {line}" if line else "")


def _key_lines(text: str) -> dict:
    """{dotted name: line number} of each `name = value` under its [table] header. A plain scan, for
    error messages only: a key it does not find (inside an inline table, say) is named without its line."""
    lines, table = {}, ""
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        header = re.fullmatch(r"\[\s*([\w.\s-]+?)\s*\]", line)
        if header:
            table = re.sub(r"\s*\.\s*", ".", header.group(1))
            continue
        assignment = re.match(r"([\w.\s-]+?)\s*=", line)
        if assignment:
            name = re.sub(r"\s*\.\s*", ".", assignment.group(1))
            lines.setdefault(f"{table}.{name}" if table else name, number)
    return lines


def load_toml(path) -> dict:
    """A TOML parameter file as a nested dict; ParameterError naming the file and line on failure."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise ParameterError(f"parameter file {str(path)!r} does not exist") from None
    except IsADirectoryError:
        raise ParameterError(f"parameter file {str(path)!r} is a folder; give a .toml file") from None
    except (OSError, UnicodeDecodeError) as error:
        raise ParameterError(f"parameter file {str(path)!r} cannot be read: {error}") from None
    try:
        return TomlTree(tomllib.loads(text), path, text)
    except tomllib.TOMLDecodeError as error:
        raise ParameterError(f"parameter file {str(path)!r} is not valid TOML: {error}") from None


def build(model_cls, overrides=None, toml: dict | None = None, sets=()):
    """The model from defaults <- a TOML tree <- overrides (dict of dotted keys) <- --set strings."""
    flat = dict(flatten(toml or {}))
    where = {key: toml.where(key) for key in flat} if isinstance(toml, TomlTree) else {}
    typed = {}  # values as the user typed them (--set's text, a studio box's): errors show that, not 'inf' for 1e400
    every = leaves(model_cls)
    numeric = {leaf.name for leaf in every if leaf.kind in (int, float)}
    for key, value in (overrides or {}).items():
        where.pop(key, None)
        if isinstance(value, str):  # a box's text (the studio): read as --set's is, and shown as typed
            typed[key] = value
            value = parse_value(value) if key in numeric else value  # 'nan' is a float there, as on the command line
        flat[key] = value
    lists = {leaf.name: leaf for leaf in every if leaf.is_list}
    from_sets = set()  # their errors show how to write a list in --set
    for item in sets:
        if "=" not in item:
            raise ParameterError(f"--set {item!r} is not allowed; use name=value, e.g. burst.count=400")
        key, text = (part.strip() for part in item.split("=", 1))
        flat[key] = parse_list(text) if key in lists else parse_value(text)
        where.pop(key, None)
        typed[key] = text
        from_sets.add(key)

    def shown(key, value) -> str:
        return typed[key] if key in typed else repr(value)

    names = _leaf_names(model_cls)
    for key, value in flat.items():
        if key not in names:
            close = difflib.get_close_matches(key, names, n=1)
            hint = f"; did you mean {close[0]!r}?" if close else "; see the list with fx show"
            raise ParameterError(f"unknown parameter {key!r}{where.get(key, '')}{hint}", key)
        if isinstance(value, float) and not math.isfinite(value):
            said = f"{key}={shown(key, value)}{where.get(key, '')}"
            raise ParameterError(f"{said} is not allowed; use a finite number", key)
    try:
        return model_cls.model_validate(_nested(flat))
    except pydantic.ValidationError as error:
        problem = error.errors()[0]
        location = problem["loc"]
        item = ""
        if len(location) > 1 and isinstance(location[-1], int):  # an item of a list: the message names the list
            item, location = f"item {problem.get('input')!r}: ", location[:-1]
        key = ".".join(str(part) for part in location)
        given = flat.get(key, problem.get("input")) if item else problem.get("input")
        allowed = {row[0]: row for row in rows(model_cls)}.get(key)
        span = f" (allowed: {allowed[3]} {allowed[2]})".replace(" )", ")") if allowed and allowed[3] else ""
        example = ""
        if key in from_sets and key in lists and lists[key].choices:  # from --set: how to write a list (two choices)
            example = f"; e.g. --set {key}={','.join(map(str, lists[key].choices[:2]))}"
        raise ParameterError(
            f"{key}={shown(key, given)}{where.get(key, '')}: {item}{problem['msg'].lower()}{span}{example}", key
        ) from None


def as_flat_dict(params) -> dict:
    """Every leaf of a model instance by dotted name (for metadata and caching)."""
    return flatten(params.model_dump())
