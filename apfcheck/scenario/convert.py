"""Converters for scenario TOML values: each checks one value and names its key when it fails.

A converter is ``convert(value, key) -> value``; it raises :class:`~apfcheck.errors.InvalidScenario`
with the dotted ``key`` and a one-line message quoting the value (:func:`show`).  The model's
field declarations (:mod:`apfcheck.scenario.model`) name the converter of each key, and the
parser (:mod:`apfcheck.scenario.io`) applies them.

Examples
--------
>>> positive(0.5, "sim.dt")
0.5
>>> positive(0, "sim.dt")
Traceback (most recent call last):
...
apfcheck.errors.InvalidScenario: sim.dt: expected a number > 0.0, got 0
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from typing import Any

from apfcheck.errors import InvalidScenario

__all__ = [
    "ID",
    "array",
    "boolean",
    "bounds",
    "choice",
    "ident",
    "integer",
    "nonempty_text",
    "nonnegative",
    "number",
    "point",
    "positive",
    "real",
    "show",
    "text",
]


def show(value: Any) -> str:
    """Render a received value for an error message, on one line and bounded in length."""
    try:
        shown = repr(value)
    except RecursionError:
        # TOML builds arbitrarily deep tables from one dotted key; don't recurse into them.
        return f"<{type(value).__name__} nested too deeply to show>"
    shown = shown.replace("\n", " ")
    return shown if len(shown) <= 80 else shown[:77] + "..."


def as_float(value: Any, key: str) -> float:
    """A TOML number as a float, which may be inf or nan; anything else is refused."""
    # bool is an int subclass in Python; a TOML `true` is never a number here.
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InvalidScenario(key, f"expected a number, got {show(value)}")
    try:
        return float(value)
    except OverflowError:
        raise InvalidScenario(key, f"number out of range, got {show(value)}") from None


def real(value: Any, key: str) -> float:
    out = as_float(value, key)
    if not math.isfinite(out):
        raise InvalidScenario(key, f"expected a finite number, got {show(value)}")
    return out


def number(*, lo: float | None = None, hi: float | None = None, lo_open: bool = False,
            hi_open: bool = False) -> Callable[[Any, str], float]:
    def convert(value: Any, key: str) -> float:
        out = real(value, key)
        if lo is not None and (out < lo or (lo_open and out == lo)):
            bound = f"> {lo}" if lo_open else f">= {lo}"
            raise InvalidScenario(key, f"expected a number {bound}, got {show(value)}")
        if hi is not None and (out > hi or (hi_open and out == hi)):
            bound = f"< {hi}" if hi_open else f"<= {hi}"
            raise InvalidScenario(key, f"expected a number {bound}, got {show(value)}")
        return out

    return convert


positive = number(lo=0.0, lo_open=True)
nonnegative = number(lo=0.0)


def integer(*, lo: int, hi: int, limit: str = "") -> Callable[[Any, str], int]:
    # ``limit`` names the constant of apfcheck.scenario.limits that ``hi`` comes from.
    named = f" ({limit})" if limit else ""

    def convert(value: Any, key: str) -> int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise InvalidScenario(key, f"expected an integer, got {show(value)}")
        if not lo <= value <= hi:
            raise InvalidScenario(key, f"expected an integer in [{lo}, {hi}]{named}, "
                                  f"got {show(value)}")
        return value

    return convert


def boolean(value: Any, key: str) -> bool:
    if not isinstance(value, bool):
        raise InvalidScenario(key, f"expected true or false, got {show(value)}")
    return value


def text(value: Any, key: str) -> str:
    if not isinstance(value, str):
        raise InvalidScenario(key, f"expected a string, got {show(value)}")
    return value


def choice(options: tuple[str, ...]) -> Callable[[Any, str], str]:
    def convert(value: Any, key: str) -> str:
        if value not in options or not isinstance(value, str):
            raise InvalidScenario(
                key, f"expected one of {', '.join(repr(o) for o in options)}, got {show(value)}"
            )
        return value

    return convert


def array(item: Callable[[Any, str], Any], *, length: int | None = None,
           min_length: int = 0) -> Callable[[Any, str], tuple]:
    def convert(value: Any, key: str) -> tuple:
        if not isinstance(value, list):
            raise InvalidScenario(key, f"expected an array, got {show(value)}")
        if length is not None and len(value) != length:
            raise InvalidScenario(key, f"expected {length} entries, got {show(value)}")
        if len(value) < min_length:
            raise InvalidScenario(
                key, f"expected at least {min_length} entries, got {show(value)}")
        return tuple(item(v, f"{key}[{i}]") for i, v in enumerate(value))

    return convert


point = array(real, length=2)


def bounds(value: Any, key: str) -> tuple[float, float, float, float]:
    xmin, xmax, ymin, ymax = array(real, length=4)(value, key)
    if not (xmin < xmax and ymin < ymax):
        raise InvalidScenario(key, f"expected xmin < xmax and ymin < ymax, got {show(value)}")
    return (xmin, xmax, ymin, ymax)


ID = re.compile(r"[a-z0-9][a-z0-9._-]*")


def ident(value: Any, key: str) -> str:
    out = text(value, key)
    if not ID.fullmatch(out):
        raise InvalidScenario(key, f"expected an id matching {ID.pattern}, got {show(value)}")
    return out


def nonempty_text(value: Any, key: str) -> str:
    out = text(value, key)
    if not out.strip():
        raise InvalidScenario(key, f"expected a non-empty string, got {show(value)}")
    return out
