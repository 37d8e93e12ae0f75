"""Sweep parameters: ``NAME=LO:HI:N`` ranges over dotted scenario keys, sampling, overrides.

Everything here is validated against the base scenario before any point runs: an unknown key,
a key that is not a number, or a bad range is an :class:`~apfcheck.errors.InvalidArgument`
naming the option and the value. Points themselves are validated later, one by one, by the
scenario loader (:func:`point_scenario`), so an invalid point is a recorded row, not a crash.
"""

from __future__ import annotations

import copy
import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from apfcheck.errors import InvalidArgument
from apfcheck.sweep.limits import MAX_INTEGER_PARAM, MAX_POINTS

__all__ = ["ParamRange", "Sample", "apply_overrides", "lookup_path", "parse_param",
           "parse_sample", "point_scenario", "sample_points", "swept_readings"]


@dataclass(frozen=True)
class ParamRange:
    """One swept key: ``path`` (dotted, list items by index), ``lo``..``hi`` in ``n`` values.

    ``integer`` is true when the base value is an int (``robots.count``, ``sim.steps``);
    sampled values are then rounded to the nearest integer.
    """

    path: str
    lo: float
    hi: float
    n: int
    integer: bool = False

    def grid(self) -> np.ndarray:
        """The ``n`` evenly spaced values, ``lo`` and ``hi`` included.

        Rounded to 12 significant digits, so ``0.1:0.4:4`` gives 0.3 itself and not
        0.30000000000000004: a grid point that names a preset's value *is* that value. An
        integer key's values are rounded to integers instead (12 digits would move a seed
        past 10**12).

        Examples
        --------
        >>> ParamRange("k", 0.1, 0.4, 4).grid().tolist()
        [0.1, 0.2, 0.3, 0.4]
        >>> ParamRange("sim.seed", 0, 2**53, 2, integer=True).grid().tolist()
        [0.0, 9007199254740992.0]
        """
        values = np.linspace(self.lo, self.hi, self.n)
        if self.integer:
            return np.round(values)
        return np.array([float(f"{v:.12g}") for v in values])

    def cast(self, value: float) -> float | int:
        """``value`` as the key's type (rounded for integer keys)."""
        return round(float(value)) if self.integer else float(value)


@dataclass(frozen=True)
class Sample:
    """How points are drawn: ``kind`` ``grid``, ``lhs`` or ``random``; ``n`` for the last two."""

    kind: str
    n: int = 0


def lookup_path(doc: Any, path: str) -> Any:
    """The value at dotted ``path`` of a scenario document (list items by index).

    Raises ``KeyError`` naming the first part that is not there.

    Examples
    --------
    >>> lookup_path({"robots": [{"start": [1, 2]}]}, "robots.0.start")
    [1, 2]
    >>> lookup_path({"robots": []}, "robots.0")
    Traceback (most recent call last):
    ...
    KeyError: '0'
    """
    node = doc
    for part in path.split("."):
        if isinstance(node, Mapping) and part in node:
            node = node[part]
        elif isinstance(node, list) and part.isdigit() and int(part) < len(node):
            node = node[int(part)]
        else:
            raise KeyError(part)
    return node


def parse_param(text: str, base_doc: Mapping[str, Any]) -> ParamRange:
    """Parse ``NAME=LO:HI:N`` against the base scenario's TOML document.

    Examples
    --------
    >>> doc = {"potential": {"k_rep": 0.3}, "robots": {"count": 5}}
    >>> parse_param("potential.k_rep=0.1:0.4:4", doc)
    ParamRange(path='potential.k_rep', lo=0.1, hi=0.4, n=4, integer=False)
    >>> parse_param("robots.count=1:3:3", doc).integer
    True
    >>> parse_param("potential.k_ref=0:1:2", doc)
    Traceback (most recent call last):
    ...
    apfcheck.errors.InvalidArgument: param: unknown scenario key 'potential.k_ref'
    >>> parse_param("robots.count=0:1e20:2", doc)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    apfcheck.errors.InvalidArgument: param robots.count: an integer key's LO and HI must lie ...
    """
    name, sep, spec = text.partition("=")
    name = name.strip()
    if not sep or not name:
        raise InvalidArgument(f"param: expected NAME=LO:HI:N, got {text!r}")
    parts = spec.split(":")
    if len(parts) != 3:
        raise InvalidArgument(f"param {name}: expected LO:HI:N, got {spec!r}")
    try:
        lo, hi = float(parts[0]), float(parts[1])
    except ValueError:
        raise InvalidArgument(f"param {name}: LO and HI must be numbers, got {spec!r}") from None
    try:
        n = int(parts[2])
    except ValueError:
        raise InvalidArgument(f"param {name}: N must be an integer, got {parts[2]!r}") from None
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise InvalidArgument(f"param {name}: LO and HI must be finite, got {spec!r}")
    if lo > hi:
        raise InvalidArgument(f"param {name}: LO must not exceed HI, got {spec!r}")
    if n < 1 or n > MAX_POINTS:
        raise InvalidArgument(f"param {name}: N must be in 1..{MAX_POINTS}, got {n}")
    if n > 1 and lo == hi:
        raise InvalidArgument(f"param {name}: LO equals HI but N = {n}; use N = 1")
    try:
        base = lookup_path(base_doc, name)
    except KeyError:
        raise InvalidArgument(f"param: unknown scenario key {name!r}") from None
    if isinstance(base, bool) or not isinstance(base, int | float):
        raise InvalidArgument(f"param: scenario key {name!r} is not a number "
                              f"(its value is {base!r})")
    integer = isinstance(base, int)
    if integer and max(abs(lo), abs(hi)) > MAX_INTEGER_PARAM:
        # Past 2**53 a float no longer holds every integer, and past 2**63 the table's
        # integer column cannot hold the value at all.
        raise InvalidArgument(f"param {name}: an integer key's LO and HI must lie in "
                              f"[-{MAX_INTEGER_PARAM}, {MAX_INTEGER_PARAM}] "
                              f"(MAX_INTEGER_PARAM), got {spec!r}")
    return ParamRange(name, lo, hi, n, integer=integer)


def parse_sample(text: str) -> Sample:
    """Parse ``grid``, ``lhs:N`` or ``random:N``.

    Examples
    --------
    >>> parse_sample("lhs:20")
    Sample(kind='lhs', n=20)
    >>> parse_sample("sobol")
    Traceback (most recent call last):
    ...
    apfcheck.errors.InvalidArgument: sample: expected grid, lhs:N or random:N, got 'sobol'
    """
    kind, sep, count = text.strip().partition(":")
    if kind == "grid" and not sep:
        return Sample("grid")
    if kind in ("lhs", "random") and sep:
        try:
            n = int(count)
        except ValueError:
            n = 0
        if 1 <= n <= MAX_POINTS:
            return Sample(kind, n)
        raise InvalidArgument(f"sample: N must be an integer in 1..{MAX_POINTS}, got {text!r}")
    raise InvalidArgument(f"sample: expected grid, lhs:N or random:N, got {text!r}")


def sample_points(ranges: Sequence[ParamRange], sample: Sample, *, seed: int = 0
                  ) -> list[dict[str, float | int]]:
    """The sweep's points, each ``{path: value}``, in a fixed order for a given seed.

    ``grid`` is the full product of every range's ``N`` values; ``lhs:N`` is a Latin
    hypercube (:class:`scipy.stats.qmc.LatinHypercube`) and ``random:N`` uniform draws, both
    scaled to ``[LO, HI]`` and seeded.

    Examples
    --------
    >>> r = [ParamRange("a", 0.0, 1.0, 2), ParamRange("b", 1.0, 3.0, 3)]
    >>> len(sample_points(r, Sample("grid")))
    6
    >>> pts = sample_points(r, Sample("lhs", 4), seed=1)
    >>> len(pts), all(0 <= p["a"] <= 1 and 1 <= p["b"] <= 3 for p in pts)
    (4, True)
    """
    if not ranges:
        raise InvalidArgument("param: give at least one --param NAME=LO:HI:N")
    if len({r.path for r in ranges}) != len(ranges):
        raise InvalidArgument("param: a key is given twice")
    if sample.kind == "grid":
        total = math.prod(r.n for r in ranges)
        if total > MAX_POINTS:
            raise InvalidArgument(f"param: the grid has {total} points, more than {MAX_POINTS}")
        axes = [[r.cast(v) for v in r.grid()] for r in ranges]
        return [dict(zip((r.path for r in ranges), combo, strict=True))
                for combo in itertools.product(*axes)]
    if sample.kind == "lhs":
        from scipy.stats import qmc

        unit = qmc.LatinHypercube(d=len(ranges), seed=seed).random(sample.n)
    elif sample.kind == "random":
        unit = np.random.default_rng(seed).random((sample.n, len(ranges)))
    else:
        raise InvalidArgument(f"sample: unknown kind {sample.kind!r}")
    lo = np.array([r.lo for r in ranges])
    hi = np.array([r.hi for r in ranges])
    values = lo + unit * (hi - lo)
    return [{r.path: r.cast(v) for r, v in zip(ranges, row, strict=True)} for row in values]


def apply_overrides(doc: Mapping[str, Any], values: Mapping[str, float | int]
                    ) -> dict[str, Any]:
    """A deep copy of the TOML document with each dotted key set to its value.

    Examples
    --------
    >>> apply_overrides({"a": {"b": [1.0, 2.0]}}, {"a.b.1": 5.0})
    {'a': {'b': [1.0, 5.0]}}
    """
    out = copy.deepcopy(dict(doc))
    for path, value in values.items():
        *head, last = path.split(".")
        node: Any = lookup_path(out, ".".join(head)) if head else out
        if isinstance(node, list):
            node[int(last)] = value
        else:
            node[last] = value
    return out


def _set_paths(table: Mapping[str, Any], prefix: str = "") -> list[str]:
    out = []
    for k, v in table.items():
        key = f"{prefix}{k}"
        out += _set_paths(v, key + ".") if isinstance(v, Mapping) else [key]
    return out


def _touches(a: str, b: str) -> bool:
    """Whether two dotted keys overlap (equal, or one holds the other)."""
    return a == b or a.startswith(b + ".") or b.startswith(a + ".")


def swept_readings(base_doc: Mapping[str, Any], paths) -> list[str]:
    """``assumption/reading`` of every reading that sets one of the swept keys ``paths``.

    At a sweep point those readings are dropped (see :func:`point_scenario`): the sweep fixes
    the key, so re-running a claim under a reading that overwrites it would measure the
    reading, not the point.

    Examples
    --------
    >>> doc = {"assumptions": [{"id": "a", "text": "t", "readings": [
    ...     {"name": "fast", "set": {"cbf": {"alpha": 2.0}}},
    ...     {"name": "wide", "set": {"cbf": {"d_min": 0.2}}}]}]}
    >>> swept_readings(doc, ["cbf.alpha"])
    ['a/fast']
    """
    out = []
    for a in base_doc.get("assumptions", ()) or ():
        if not isinstance(a, Mapping):
            continue
        for r in a.get("readings", ()) or ():
            if any(_touches(k, p) for k in _set_paths(r.get("set", {})) for p in paths):
                out.append(f"{a.get('id')}/{r.get('name')}")
    return out


def point_scenario(base_doc: Mapping[str, Any], values: Mapping[str, float | int]):
    """Apply the overrides and validate: the point's Scenario, or raise InvalidScenario.

    The result is a new scenario (never a preset, whatever it was built from). Assumption
    readings that set a swept key are dropped (:func:`swept_readings`): at a point the sweep
    decides that key, so the sensitivity pass must not overwrite it.
    """
    from apfcheck.scenario import derive

    return derive(base_doc, values, drop_readings=True, validate_readings=True)
