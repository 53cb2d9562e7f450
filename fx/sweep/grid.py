"""The sweep grid: `--set` value lists and ranges, `--seeds`, and their cartesian product.

Value syntax (one `--set` per parameter, repeatable):

    --set burst.count=100,200,400     a list: each item is what `fx render --set` accepts
                                      (TOML literals; commas inside [..] or quotes do not split)
    --set spark.drag=0.5:2:4          a range: n evenly spaced values from lo to hi inclusive,
                                      v_k = lo + k (hi - lo) / (n - 1), rounded to 6 significant digits
    --set look.bloom=1.2              one value: applied to every variant, not varied
    --seeds 0-3   --seeds 0,5,9   --seeds 0-2,7

Errors are split in two. Up front (ParameterError before any job starts, the CLI exits 2): an
unknown parameter name (with a "did you mean"), malformed syntax (no '=', an empty item, a range
that is not lo:hi:n, a range on a parameter that is not a number, a range whose values are not
whole for an integer parameter), bad seeds, the same parameter set twice, too many variants.
Per cell (the variant fails, the others render): a value the parameter model rejects (out of range,
wrong type, not one of the choices), and anything that goes wrong while that variant is built,
simulated or rendered. If every variant is rejected by the model, that is an up-front error too:
a sheet of nothing but failures would say less than the one line.
"""

import dataclasses
import difflib
import itertools
import math
import typing

from fx import validate
from fx.errors import ParameterError

MAX_VARIANTS = 1024


@dataclasses.dataclass(frozen=True)
class Axis:
    """One swept parameter: its dotted key and the value texts, in order (parameters of the grid)."""

    key: str
    values: tuple[str, ...]

    @property
    def varied(self) -> bool:
        return len(self.values) > 1


@dataclasses.dataclass(frozen=True)
class Variant:
    """One cell of the grid: the `--set` strings that make it, its seed, and the varied values
    (key, text) that label it. `index` is its place in the product (row-major, seeds innermost)."""

    index: int
    sets: tuple[str, ...]
    seed: int
    varied: tuple[tuple[str, str], ...]


def split_items(text: str) -> list[str]:
    """Split a value list on commas that are outside brackets, braces and quotes."""
    items, depth, quote, start = [], 0, None, 0
    for k, char in enumerate(text):
        if quote:
            if char == quote:
                quote = None
        elif char in "\"'":
            quote = char
        elif char in "[{":
            depth += 1
        elif char in "]}":
            depth -= 1
        elif char == "," and depth == 0:
            items.append(text[start:k].strip())
            start = k + 1
    items.append(text[start:].strip())
    return items


def _leaf_annotation(model_cls, key: str):
    """The type annotation of a dotted leaf key of a parameter model class, or None."""
    node = model_cls
    for part in key.split("."):
        fields = getattr(node, "model_fields", None)
        if not fields or part not in fields:
            return None
        node = fields[part].annotation
    return node


def _check_key(model_cls, key: str) -> None:
    """Unknown keys fail up front, with a "did you mean" (also for a unique last component)."""
    from fx import params

    names = [row[0] for row in params.rows(model_cls)]
    if key in names:
        return
    close = difflib.get_close_matches(key, names, n=1)
    ending = [name for name in names if name.endswith("." + key)]
    if len(ending) == 1:
        close = ending
    hint = f"; did you mean {close[0]!r}?" if close else "; see the list with fx show"
    raise ParameterError(f"unknown parameter {key!r}{hint}")


def _number(text: str, item: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise ParameterError(
            f"--set {item!r}: {text!r} is not a finite number; ranges are lo:hi:n, e.g. spark.drag=0.5:2:4"
        )
    return value


def _range_values(model_cls, key: str, text: str, item: str) -> tuple[str, ...]:
    parts = text.split(":")
    if len(parts) != 3:
        raise ParameterError(
            f"--set {item!r} is not allowed; a range is lo:hi:n (n values, both ends included), e.g. {key}=0.5:2:4"
        )
    kind = _leaf_annotation(model_cls, key)
    if kind not in (int, float):
        raise ParameterError(f"--set {item!r}: {key} is not a number, so it takes a list (a,b,c), not a range")
    lo, hi = _number(parts[0], item), _number(parts[1], item)
    try:
        count = int(parts[2])
    except ValueError:
        count = 0
    if not 1 <= count <= MAX_VARIANTS:
        raise ParameterError(
            f"--set {item!r}: the count {parts[2]!r} is not allowed; use a whole number from 1 to {MAX_VARIANTS}"
        )
    if count == 1 and lo != hi:
        raise ParameterError(f"--set {item!r}: one value cannot span {parts[0]} to {parts[1]}; use n >= 2")
    values = [lo + k * (hi - lo) / (count - 1) for k in range(count)] if count > 1 else [lo]
    if kind is int:
        if any(abs(v - round(v)) > 1e-9 * max(1.0, abs(v)) for v in values):
            raise ParameterError(
                f"--set {item!r}: {key} is a whole number and these steps are not; choose n "
                f"so that (hi - lo) / (n - 1) is whole"
            )
        return tuple(str(int(round(v))) for v in values)
    return tuple(repr(float(f"{v:.6g}")) for v in values)


def parse_set(model_cls, item: str) -> Axis:
    """One `--set KEY=VALUES` string as an Axis; syntax and the key are checked here, values later."""
    if "=" not in item:
        raise ParameterError(f"--set {item!r} is not allowed; use name=value, name=a,b,c or name=lo:hi:n")
    key, text = (part.strip() for part in item.split("=", 1))
    _check_key(model_cls, key)
    if not text:
        raise ParameterError(f"--set {item!r} has no value; use name=value, name=a,b,c or name=lo:hi:n")
    kind = _leaf_annotation(model_cls, key)
    is_list = typing.get_origin(kind) is list
    if ":" in text and not is_list and "," not in text and not text.startswith(("[", "'", '"')):
        return Axis(key, _range_values(model_cls, key, text, item))
    values = tuple(split_items(text))
    if any(not value for value in values):
        raise ParameterError(f"--set {item!r} has an empty item; separate values with single commas")
    return Axis(key, values)


def parse_seeds(text: str) -> tuple[int, ...]:
    """`--seeds`: comma-separated seeds and inclusive ranges a-b, e.g. 0-3 or 0,5,9 or 0-2,7."""
    seeds: list[int] = []
    for item in split_items(text):
        low, dash, high = item.partition("-")
        try:
            first = int(low)
            last = int(high) if dash else first
        except ValueError:
            raise ParameterError(
                f"--seeds {text!r} is not allowed; use seeds and ranges such as 0-3 or 0,5,9"
            ) from None
        if last < first:
            raise ParameterError(f"--seeds {text!r}: the range {item!r} runs backwards; write {last}-{first}")
        if last - first >= MAX_VARIANTS:
            raise ParameterError(f"--seeds {text!r} gives more than {MAX_VARIANTS} seeds")
        seeds += [validate.seed("--seeds", s) for s in range(first, last + 1)]
    if len(set(seeds)) != len(seeds):
        raise ParameterError(f"--seeds {text!r} names a seed twice")
    return tuple(seeds)


def product(model_cls, sets, seeds=(0,)) -> tuple[list[Axis], list[Variant]]:
    """Axes and the row-major cartesian product of their values with the seeds (seeds innermost)."""
    axes = [parse_set(model_cls, item) for item in sets]
    keys = [axis.key for axis in axes]
    for key in keys:
        if keys.count(key) > 1:
            raise ParameterError(f"--set {key} is given twice; list its values in one --set, e.g. {key}=a,b")
    total = math.prod(len(axis.values) for axis in axes) * len(seeds)
    if total > MAX_VARIANTS:
        raise ParameterError(f"the sweep has {total} variants; at most {MAX_VARIANTS} are allowed")
    variants = []
    for index, (*values, seed) in enumerate(itertools.product(*(axis.values for axis in axes), seeds)):
        sets_ = tuple(f"{axis.key}={value}" for axis, value in zip(axes, values))
        varied = tuple((axis.key, value) for axis, value in zip(axes, values) if axis.varied)
        variants.append(Variant(index, sets_, seed, varied))
    return axes, variants


def short_names(keys) -> dict:
    """Label names: the last component of each key (burst.count -> count) where that is unambiguous."""
    last = [key.rsplit(".", 1)[-1] for key in keys]
    return {key: (tail if last.count(tail) == 1 else key) for key, tail in zip(keys, last)}


def label(variant: Variant, names: dict, seeds_varied: bool) -> str:
    """A cell's label: the varied values, then the seed when more than one seed is swept."""
    parts = [f"{names[key]}={value}" for key, value in variant.varied]
    if seeds_varied or not parts:
        parts.append(f"seed {variant.seed}")
    return "  ".join(parts)
