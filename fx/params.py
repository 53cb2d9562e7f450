"""Parameter trees: preset parameters as frozen pydantic models, overridden by TOML files and
`--set a.b=c` strings, validated with one clear error line.

Every leaf field declares its unit and range in the model (Field(description=..., ge=..., le=...,
json_schema_extra={"unit": ...})), so `fx show` can print the tree and errors can say what is allowed.
"""

import difflib
import math
import tomllib
from pathlib import Path

import pydantic

from fx.errors import ParameterError


class Params(pydantic.BaseModel):
    """Base of preset parameter models (parameters: frozen, strict about unknown keys)."""

    model_config = pydantic.ConfigDict(extra="forbid", frozen=True, validate_default=True, strict=True)


def field(default, help: str, unit: str = "", ge=None, le=None, gt=None, min_length=None):
    """A documented leaf parameter."""
    return pydantic.Field(default, description=help, ge=ge, le=le, gt=gt, min_length=min_length,
                          json_schema_extra={"unit": unit})


def rows(model_cls, prefix: str = ""):
    """(name, default, unit, range, help) for every leaf of a model class, depth first."""
    out = []
    for name, info in model_cls.model_fields.items():
        key = f"{prefix}{name}"
        annotation = info.annotation
        if isinstance(annotation, type) and issubclass(annotation, Params):
            out += rows(annotation, key + ".")
            continue
        extra = info.json_schema_extra or {}
        low = high = None
        for meta in info.metadata:
            for attr in ("ge", "gt"):
                if getattr(meta, attr, None) is not None:
                    low = (attr, getattr(meta, attr))
            for attr in ("le", "lt"):
                if getattr(meta, attr, None) is not None:
                    high = (attr, getattr(meta, attr))
        span = ""
        choices = _choices(annotation)
        if choices:
            span = choices[0] if choices[0].startswith("a list") else "one of " + ", ".join(choices)
        elif low or high:
            left = f"{'[' if low and low[0] == 'ge' else '('}{low[1] if low else '-inf'}"
            right = f"{high[1] if high else 'inf'}{']' if high and high[0] == 'le' else ')'}"
            span = f"{left}, {right}"
        out.append((key, info.default, extra.get("unit", ""), span, info.description or ""))
    return out


def _choices(annotation) -> list:
    """The allowed values of a Literal (or a list of Literal) annotation, else []."""
    import typing

    args = typing.get_args(annotation)
    if typing.get_origin(annotation) is typing.Literal:
        return [str(a) for a in args]
    if typing.get_origin(annotation) is list and args:
        inner = _choices(args[0])
        return [f"a list from {', '.join(inner)}"] if inner else []
    return []


def _leaf_names(model_cls):
    return [row[0] for row in rows(model_cls)]


def _parse_value(text: str):
    """A --set value: a TOML literal if it parses (numbers, booleans, strings, lists), else the text."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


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


def _flatten(tree: dict, prefix: str = "") -> dict:
    out = {}
    for key, value in tree.items():
        if isinstance(value, dict):
            out.update(_flatten(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def load_toml(path) -> dict:
    """A TOML parameter file as a nested dict; ParameterError naming the file and line on failure."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise ParameterError(f"parameter file {str(path)!r} does not exist") from None
    except (OSError, UnicodeDecodeError) as error:
        raise ParameterError(f"parameter file {str(path)!r} cannot be read: {error}") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise ParameterError(f"parameter file {str(path)!r} is not valid TOML: {error}") from None


def build(model_cls, overrides=None, toml: dict | None = None, sets=()):
    """The model from defaults <- a TOML tree <- overrides (dict of dotted keys) <- --set strings."""
    flat = dict(_flatten(toml or {}))
    for key, value in (overrides or {}).items():
        flat[key] = value
    for item in sets:
        if "=" not in item:
            raise ParameterError(f"--set {item!r} is not allowed; use name=value, e.g. burst.count=400")
        key, text = item.split("=", 1)
        flat[key.strip()] = _parse_value(text.strip())
    names = _leaf_names(model_cls)
    for key, value in flat.items():
        if key not in names:
            close = difflib.get_close_matches(key, names, n=1)
            hint = f"; did you mean {close[0]!r}?" if close else "; see the list with fx show"
            raise ParameterError(f"unknown parameter {key!r}{hint}")
        if isinstance(value, float) and not math.isfinite(value):
            raise ParameterError(f"{key}={value!r} is not allowed; use a finite number")
    try:
        return model_cls.model_validate(_nested(flat))
    except pydantic.ValidationError as error:
        problem = error.errors()[0]
        key = ".".join(str(part) for part in problem["loc"])
        allowed = {row[0]: row for row in rows(model_cls)}.get(key)
        span = f" (allowed: {allowed[3]} {allowed[2]})".replace(" )", ")") if allowed and allowed[3] else ""
        raise ParameterError(f"{key}={problem.get('input')!r}: {problem['msg'].lower()}{span}") from None


def as_flat_dict(params) -> dict:
    """Every leaf of a model instance by dotted name (for metadata and caching)."""
    return _flatten(params.model_dump())
