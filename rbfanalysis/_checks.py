"""Input validation shared by the parameter and result dataclasses.

Each check returns the value converted (float or int) or raises a ``ValueError`` that names the
parameter and the accepted range, so that bad input is reported before any work starts.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["finite", "in_range", "positive", "nonnegative", "integer", "numbers"]


def finite(name: str, value) -> float:
    """``value`` as a float; it must be finite."""
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite number; got {value!r}") from None
    if not math.isfinite(value):
        raise ValueError(f"{name} must be a finite number; got {value!r}")
    return value


def in_range(name: str, value, low: float = -math.inf, high: float = math.inf,
             low_open: bool = True, high_open: bool = True) -> float:
    """``value`` as a finite float in the interval from ``low`` to ``high``."""
    value = finite(name, value)
    above = value > low if low_open else value >= low
    below = value < high if high_open else value <= high
    if not (above and below):
        raise ValueError(f"{name} must be {interval_rule(low, high, low_open, high_open)}; "
                         f"got {value!r}")
    return value


def interval_rule(low: float, high: float, low_open: bool, high_open: bool) -> str:
    """The interval in words: ``> low``, ``>= low`` (no upper end) or ``in [low, high)`` etc."""
    if high == math.inf:
        return f"> {low:g}" if low_open else f">= {low:g}"
    return f"in {'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}"


def positive(name: str, value) -> float:
    """``value`` as a finite float > 0."""
    return in_range(name, value, 0.0)


def nonnegative(name: str, value) -> float:
    """``value`` as a finite float >= 0."""
    return in_range(name, value, 0.0, low_open=False)


def integer(name: str, value, minimum: int) -> int:
    """``value`` as an int >= ``minimum`` (booleans and fractional numbers are refused)."""
    ok = not isinstance(value, bool)
    try:
        ok = ok and float(value).is_integer() and value >= minimum
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ValueError(f"{name} must be an integer >= {minimum}; got {value!r}")
    return int(value)


def numbers(name: str, value, n: int, check=finite) -> tuple:
    """``value`` as a tuple of ``n`` numbers, each passed through ``check`` with the name
    ``name[i]``; a wrong length or a non-number names the field."""
    try:
        items = [float(v) for v in np.ravel(np.asarray(value, dtype=object))]
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be {n} numbers; got {value!r}") from None
    if len(items) != n:
        raise ValueError(f"{name} must be {n} numbers; got {len(items)} ({value!r})")
    return tuple(check(f"{name}[{i}]", v) for i, v in enumerate(items))
