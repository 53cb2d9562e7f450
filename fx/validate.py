"""Argument checks shared by the public API: each raises ParameterError naming the argument,
the value it got and what is allowed, so no bad value ever reaches a kernel."""

from __future__ import annotations

import math
import numbers

import numpy as np

from fx.errors import ParameterError


def _shown(value) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def scalar(name: str, value, *, low: float | None = None, high: float | None = None,
           low_open: bool = False, allow_inf: bool = False) -> float:
    """A real number in [low, high] (or (low, high] with low_open); NaN is always refused."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ParameterError(f"{name}={_shown(value)} is not a number; {_range(low, high, low_open)}")
    value = float(value)
    bad = math.isnan(value) or (math.isinf(value) and not allow_inf)
    bad = bad or (low is not None and (value < low or (low_open and value == low)))
    bad = bad or (high is not None and value > high)
    if bad:
        raise ParameterError(f"{name}={_shown(value)} is out of range; {_range(low, high, low_open, allow_inf)}")
    return value


def _range(low, high, low_open=False, allow_inf=False) -> str:
    finite = "" if allow_inf else "finite "
    if low is not None and high is not None:
        return f"allowed: a {finite}number in {'(' if low_open else '['}{low:g}, {high:g}]"
    if low is not None:
        return f"allowed: a {finite}number {'>' if low_open else '>='} {low:g}"
    if high is not None:
        return f"allowed: a {finite}number <= {high:g}"
    return f"allowed: a {finite}number"


def integer(name: str, value, *, low: int | None = None) -> int:
    """An int (not a bool) >= low."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or (low is not None and value < low):
        limit = f" >= {low}" if low is not None else ""
        raise ParameterError(f"{name}={_shown(value)} is not allowed; use an integer{limit}")
    return int(value)


def vector3(name: str, value) -> tuple[float, float, float]:
    """Three finite numbers, as a tuple of floats."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        arr = None
    if arr is None or arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name}={_shown(value)} is not allowed; use three finite numbers (x, y, z)")
    return tuple(float(c) for c in arr)


def unit_vector3(name: str, value) -> tuple[float, float, float]:
    """A non-zero 3-vector, normalised."""
    vec = np.asarray(vector3(name, value))
    norm = float(np.linalg.norm(vec))
    if norm < 1e-12:
        raise ParameterError(f"{name}={_shown(value)} has zero length; use a non-zero direction")
    return tuple(float(c) for c in vec / norm)


def per_item(name: str, value, count: int, *, width: int | None = None, low: float | None = None,
             low_open: bool = False, allow_inf: bool = False) -> np.ndarray:
    """A scalar or array broadcast to (count,) or (count, width) float64, checked element-wise."""
    shape = (count,) if width is None else (count, width)
    try:
        arr = np.asarray(value, dtype=np.float64)
        arr = np.broadcast_to(arr, shape).copy()
    except (TypeError, ValueError):
        what = "a number" if width is None else f"{width} numbers"
        raise ParameterError(
            f"{name} has shape {np.shape(value)}; allowed: {what}, or an array of shape {shape}"
        ) from None
    bad = np.isnan(arr) | (np.isinf(arr) & (not allow_inf))
    if low is not None:
        bad |= (arr <= low) if low_open else (arr < low)
    if np.any(bad):
        first = np.argwhere(bad)[0]
        where = int(first[0])
        raise ParameterError(
            f"{name}[{where}]={_shown(arr[tuple(first)].item())} is out of range; {_range(low, None, low_open, allow_inf)}"
        )
    return arr


def choice(name: str, value, allowed) -> str:
    if value not in allowed:
        raise ParameterError(f"{name}={_shown(value)} is not allowed; use one of {', '.join(map(str, allowed))}")
    return value
