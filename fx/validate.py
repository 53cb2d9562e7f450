"""Argument checks shared by the public API: each raises ParameterError naming the argument,
the value it got and what is allowed, so no bad value ever reaches a kernel.

Magnitudes are limited to LIMIT (1e18 in SI units) in every precision: beyond that, float32
fields would store inf, and squared distances would overflow inside kernels.
"""

import math
import numbers

import numpy as np

from fx.errors import ParameterError

LIMIT = 1e18


def _shown(value) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _range(low, high, low_open=False, allow_inf=False) -> str:
    high = LIMIT if high is None else high
    if low is None:
        low_text = f"-{LIMIT:g}"
        low_open = False
    else:
        low_text = f"{low:g}"
    upper = "inf" if allow_inf else f"{high:g}"
    return f"allowed: a number in {'(' if low_open else '['}{low_text}, {upper}]"


def _is_real(value) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def _out_of_range(value: float, low, high, low_open, allow_inf) -> bool:
    if math.isnan(value):
        return True
    if math.isinf(value):
        return not (allow_inf and value > 0)
    high = LIMIT if high is None else high
    if value > high or (low is None and value < -LIMIT):
        return True
    return low is not None and (value < low or (low_open and value == low))


def scalar(
    name: str,
    value,
    *,
    low: float | None = None,
    high: float | None = None,
    low_open: bool = False,
    allow_inf: bool = False,
) -> float:
    """A real number (not a bool or string) in [low, high], or (low, high] with low_open."""
    if not _is_real(value):
        raise ParameterError(f"{name}={_shown(value)} is not a number; {_range(low, high, low_open, allow_inf)}")
    value = float(value)
    if _out_of_range(value, low, high, low_open, allow_inf):
        raise ParameterError(f"{name}={_shown(value)} is out of range; {_range(low, high, low_open, allow_inf)}")
    return value


def integer(name: str, value, *, low: int | None = None, high: int | None = None) -> int:
    """An int (not a bool) in [low, high]."""
    ok = isinstance(value, numbers.Integral) and not isinstance(value, (bool, np.bool_))
    ok = ok and (low is None or value >= low) and (high is None or value <= high)
    if not ok:
        limits = (
            " >= " + str(low)
            if high is None and low is not None
            else (f" in [{low}, {high}]" if high is not None else "")
        )
        raise ParameterError(f"{name}={_shown(value)} is not allowed; use an integer{limits}")
    return int(value)


def seed(name: str, value) -> int:
    """A seed for fx.rng: an integer in [0, 2**32)."""
    return integer(name, value, low=0, high=2**32 - 1)


def _real_array(name: str, value, what: str) -> np.ndarray:
    """value as a float64 array, refusing strings, bools and other non-numbers."""
    arr = np.asarray(value)
    if arr.dtype.kind not in "iuf":
        raise ParameterError(f"{name}={_shown(value)} is not allowed; use {what}")
    return arr.astype(np.float64)


def vector3(name: str, value) -> tuple[float, float, float]:
    """Three finite numbers, as a tuple of floats."""
    try:
        arr = _real_array(name, value, "three finite numbers (x, y, z)")
    except (TypeError, ValueError):
        arr = None
    if arr is None or arr.shape != (3,) or not np.all(np.abs(arr) <= LIMIT):
        raise ParameterError(
            f"{name}={_shown(value)} is not allowed; use three finite numbers (x, y, z) of magnitude <= {LIMIT:g}"
        )
    return tuple(float(c) for c in arr)


def rgb(name: str, value) -> tuple[float, float, float]:
    """A linear RGB colour: three finite numbers, each >= 0."""
    colour = vector3(name, value)
    if min(colour) < 0.0:
        raise ParameterError(f"{name}={_shown(value)} is not allowed; use linear RGB (r, g, b), each >= 0")
    return colour


def unit_vector3(name: str, value) -> tuple[float, float, float]:
    """A non-zero 3-vector, normalised."""
    vec = np.asarray(vector3(name, value))
    norm = float(np.linalg.norm(vec))
    if norm < 1e-12:
        raise ParameterError(f"{name}={_shown(value)} has zero length; use a non-zero direction")
    return tuple(float(c) for c in vec / norm)


def per_item(
    name: str,
    value,
    count: int,
    *,
    width: int | None = None,
    low: float | None = None,
    low_open: bool = False,
    allow_inf: bool = False,
) -> np.ndarray:
    """One value for all items or one per item: shape () or (count,) without width, (width,) or
    (count, width) with it; returned as float64 of shape (count,) or (count, width)."""
    shape = (count,) if width is None else (count, width)
    quick = _quick_per_item(value, shape, low, low_open, allow_inf)
    if quick is not None:
        return quick
    what = "a number" if width is None else f"{width} numbers"
    try:
        arr = _real_array(name, value, f"{what}, or an array of shape {shape}")
    except (TypeError, ValueError):
        raise ParameterError(
            f"{name}={_shown(value)} is not allowed; use {what}, or an array of shape {shape}"
        ) from None
    single = () if width is None else (width,)
    if arr.shape not in (single, shape):
        raise ParameterError(f"{name} has shape {arr.shape}; allowed: {what}, or an array of shape {shape}")
    arr = np.broadcast_to(arr, shape).copy()
    bad = np.isnan(arr) | np.isinf(arr) & ~((arr > 0) & allow_inf)
    bad |= np.isfinite(arr) & (np.abs(arr) > LIMIT)
    if low is not None:
        bad |= (arr <= low) if low_open else (arr < low)
    if np.any(bad):
        first = tuple(np.argwhere(bad)[0])
        raise ParameterError(
            f"{name}[{first[0]}]={_shown(arr[first].item())} is out of range; {_range(low, None, low_open, allow_inf)}"
        )
    return arr


def _quick_per_item(value, shape, low, low_open: bool, allow_inf: bool):
    """per_item's result without its checks' passes for what emitters hand over (a float64 array of
    the full shape, or a float) when every value is allowed; None otherwise (the full path then
    checks again and names the first bad value)."""
    if isinstance(value, float):
        arr = np.full(shape, value)
    elif isinstance(value, np.ndarray) and value.dtype == np.float64 and value.shape == shape:
        arr = value.copy()
    else:
        return None
    ok = np.abs(arr) <= LIMIT  # False for NaN and +-inf
    if allow_inf:
        ok |= arr == np.inf
    if low is not None:
        ok &= (arr > low) if low_open else (arr >= low)
    return arr if ok.all() else None


def flag(name: str, value) -> bool:
    """A bool (numpy bools included); no truthy strings or numbers."""
    if not isinstance(value, (bool, np.bool_)):
        raise ParameterError(f"{name}={_shown(value)} is not allowed; use True or False")
    return bool(value)


def flags(name: str, value, count: int) -> np.ndarray:
    """A bool or a (count,) array of bools."""
    arr = np.asarray(value)
    if arr.dtype != bool or arr.shape not in ((), (count,)):
        raise ParameterError(f"{name}={_shown(value)} is not allowed; use True/False or {count} bools")
    return np.broadcast_to(arr, (count,)).copy()


def names(name: str, value, allowed) -> tuple:
    """A list or tuple of names, each one of allowed (a lone string is refused, not split)."""
    if value is None:
        return ()
    if isinstance(value, str) or not isinstance(value, (list, tuple)):
        raise ParameterError(f"{name}={_shown(value)} is not allowed; use a list of names from {', '.join(allowed)}")
    for entry in value:
        choice(f"{name} entry", entry, allowed)
    return tuple(dict.fromkeys(value))


def choice(name: str, value, allowed) -> str:
    if value not in allowed:
        raise ParameterError(f"{name}={_shown(value)} is not allowed; use one of {', '.join(map(str, allowed))}")
    return value
