"""Which scenario keys a computation reads: the input side of the assumption sensitivity pass.

:func:`record_reads` collects the dotted keys (``"sim.dt"``, ``"potential.rho0"``, ``"trees"``)
that code reads from any scenario object while the block runs.  It works on the frozen
dataclasses of :mod:`apfcheck.scenario.model` themselves, so scenarios built inside the block
(a reloaded TOML, a ``dataclasses.replace`` copy) are seen too.  The rules err on the side of
reading too much, never too little:

- a read of a field records that key; any read of a tree or fire records ``"trees"`` or
  ``"fires"`` (the layout);
- hashing or comparing a scenario object records every key it holds, because a cache or a
  dict keyed by it may later answer without reading anything;
- dumping a scenario to TOML records every key, because the text carries all of them (and may
  key a cache in turn).

:func:`traced_cache` is ``functools.lru_cache`` for functions keyed by a scenario: it stores the
keys the computation read with the value and replays them on a hit, so a cached answer neither
hides its reads nor counts as reading everything.

This module only observes; it never changes a value.  It must not import claims or reports.
"""

from __future__ import annotations

import contextlib
import functools
from collections.abc import Callable, Iterator
from dataclasses import fields, is_dataclass
from typing import Any, TypeVar

from apfcheck.scenario import model as _m
from apfcheck.scenario.schema import TRACED_SECTIONS

__all__ = ["cache_stats", "reads_cache", "record_reads", "traced_cache"]

F = TypeVar("F", bound=Callable[..., Any])

# Section of the TOML document each dataclass holds; trees and fires count as one key each.
# Generated from the model's tables (apfcheck.scenario.schema), never listed here.
_SECTIONS: dict[type, str] = TRACED_SECTIONS
_LAYOUT = tuple(_m.LAYOUT.values())
_TOP_LAYOUT = tuple(_m.LAYOUT)
_FIELDS: dict[type, frozenset[str]] = {
    cls: frozenset(f.name for f in fields(cls)) for cls in (*_SECTIONS, _m.Scenario)
}

_frames: list[set[str]] = []     # innermost last; reads go to the innermost frame
_paused: list[bool] = []         # True = not recording (innermost last)
_installed: dict[type, tuple[Any, Any, Any]] = {}
_saved_to_document: list[Callable[..., Any]] = []


def _recording() -> bool:
    return bool(_frames) and not (_paused and _paused[-1])


def _all_keys(obj: Any) -> set[str]:
    if isinstance(obj, _m.Scenario):
        keys = set(_TOP_LAYOUT)
        for name in _FIELDS[_m.Scenario]:
            value = object.__getattribute__(obj, name)
            if is_dataclass(value) and type(value) in _SECTIONS:
                keys |= _all_keys(value)
        return keys
    for base, section in _SECTIONS.items():
        if isinstance(obj, base):
            if base in _LAYOUT:
                return {section}
            return {f"{section}.{name}" for name in _FIELDS[base]}
    return set()  # pragma: no cover - only model classes are hooked


@contextlib.contextmanager
def _pause(paused: bool = True) -> Iterator[None]:
    _paused.append(paused)
    try:
        yield
    finally:
        _paused.pop()


def _hooks(cls: type) -> tuple[Any, Any, Any]:
    own = _FIELDS[cls]
    section = _SECTIONS.get(cls)
    plain_hash, plain_eq = cls.__hash__, cls.__eq__

    def get(self: Any, name: str) -> Any:
        if name in own and _recording():
            if cls is _m.Scenario:
                if name in _TOP_LAYOUT:
                    _frames[-1].add(name)
            elif cls in _LAYOUT:
                _frames[-1].add(section)  # type: ignore[arg-type]
            else:
                _frames[-1].add(f"{section}.{name}")
        return object.__getattribute__(self, name)

    def hash_(self: Any) -> int:
        if _recording():
            _frames[-1].update(_all_keys(self))
        with _pause():
            return plain_hash(self)

    def eq(self: Any, other: Any) -> Any:
        if _recording():
            _frames[-1].update(_all_keys(self))
            if isinstance(other, tuple(_FIELDS)):
                _frames[-1].update(_all_keys(other))
        with _pause():
            return plain_eq(self, other)

    return get, hash_, eq


def _install() -> None:
    from apfcheck.scenario import io

    for cls in _FIELDS:
        saved = (cls.__dict__.get("__getattribute__"), cls.__hash__, cls.__eq__)
        get, hash_, eq = _hooks(cls)
        cls.__getattribute__ = get  # type: ignore[method-assign]
        cls.__hash__ = hash_  # type: ignore[method-assign]
        cls.__eq__ = eq  # type: ignore[method-assign]
        _installed[cls] = saved
    plain = io._to_document
    _saved_to_document.append(plain)

    def to_document(s: Any) -> Any:
        if _recording():
            _frames[-1].update(_all_keys(s))
        with _pause():
            return plain(s)

    io._to_document = to_document


def _uninstall() -> None:
    from apfcheck.scenario import io

    for cls, (get, hash_, eq) in _installed.items():
        if get is None:
            del cls.__getattribute__
        else:  # pragma: no cover - the model classes define none of their own
            cls.__getattribute__ = get  # type: ignore[method-assign]
        cls.__hash__ = hash_  # type: ignore[method-assign]
        cls.__eq__ = eq  # type: ignore[method-assign]
    _installed.clear()
    io._to_document = _saved_to_document.pop()


@contextlib.contextmanager
def record_reads() -> Iterator[set[str]]:
    """Collect the scenario keys read inside the block into the yielded set.

    Blocks nest; an inner block's reads are not added to the outer one (see
    :func:`traced_cache` for the case where they should be).

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> s = load_scenario("paper")
    >>> with record_reads() as keys:
    ...     step = s.sim.dt * s.robots.max_speed
    >>> sorted(keys)
    ['robots.max_speed', 'sim.dt']
    >>> with record_reads() as keys:
    ...     _ = hash(s.potential)
    >>> "potential.rho0" in keys and "sim.dt" not in keys
    True
    """
    if not _frames:
        _install()
    frame: set[str] = set()
    _frames.append(frame)
    try:
        with _pause(False):
            yield frame
    finally:
        _frames.pop()
        if not _frames:
            _uninstall()


def traced_cache(maxsize: int = 128) -> Callable[[F], F]:
    """``functools.lru_cache(maxsize)`` that keeps the scenario keys read with each value.

    The lookup itself (hashing the scenario) records nothing; the keys the computation read are
    added to the enclosing :func:`record_reads` block on a miss and on every hit alike.  The
    wrapped function has ``cache_clear`` and ``cache_info`` as with ``lru_cache``.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> @traced_cache(maxsize=4)
    ... def step_length(s):
    ...     return s.sim.dt * s.robots.max_speed
    >>> s = load_scenario("paper")
    >>> _ = step_length(s)
    >>> with record_reads() as keys:
    ...     _ = step_length(s)  # a hit
    >>> sorted(keys)
    ['robots.max_speed', 'sim.dt']
    """

    def decorate(fn: F) -> F:
        @functools.lru_cache(maxsize=maxsize)
        def compute(*args: Any, **kwargs: Any) -> tuple[Any, frozenset[str]]:
            # Always record, even outside a traced block: a later traced hit needs the keys.
            with record_reads() as keys:
                value = fn(*args, **kwargs)
            return value, frozenset(keys)

        @functools.wraps(fn)
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            if not _frames:
                value, _ = compute(*args, **kwargs)
                return value
            with _pause():
                value, keys = compute(*args, **kwargs)
            if _recording():
                _frames[-1].update(keys)
            return value

        return _registered(wrapper, fn, compute)

    return decorate


_caches: list[Any] = []


def _registered(wrapper: Any, fn: Callable[..., Any], cache: Any) -> Any:
    """``wrapper`` with ``cache``'s ``cache_clear`` and ``cache_info``, listed for
    :func:`cache_stats`."""
    wrapper.cache_clear = cache.cache_clear
    wrapper.cache_info = cache.cache_info
    _caches.append((f"{fn.__module__}.{fn.__qualname__}", cache))
    return wrapper

#: Top-level scenario fields that reads do not record (they are not keys a reading sets);
#: a :func:`reads_cache` entry matches only a scenario equal in them too.
_UNTRACED = ("name", "lyapunov")
_MISSING = object()


def _value_at(scenario: Any, key: str) -> Any:
    section, _, name = key.partition(".")
    value = object.__getattribute__(scenario, section) if section in _FIELDS[_m.Scenario] \
        else _MISSING
    if name and value is not _MISSING:
        value = getattr(value, name, _MISSING)
    return value


def _strict(value: Any) -> Any:
    # 0.0 and -0.0 are equal floats but not the same input: compare floats bit for bit.
    if isinstance(value, float):
        return ("float", value.hex())
    if isinstance(value, (tuple, list)):
        return (type(value).__name__, tuple(_strict(v) for v in value))
    return value


def _fingerprint(scenario: Any, keys: tuple[str, ...]) -> tuple[Any, ...]:
    with _pause():
        return (tuple(_strict(object.__getattribute__(scenario, f)) for f in _UNTRACED),
                tuple(_strict(_value_at(scenario, k)) for k in keys))


class _ReadsCache:
    """The entries of one :func:`reads_cache`: (other arguments, keys read, their values,
    value), newest last."""

    def __init__(self, maxsize: int) -> None:
        self.maxsize = maxsize
        self.entries: list[tuple[Any, tuple[str, ...], tuple[Any, ...], Any]] = []
        self.hits = self.misses = 0

    def cache_info(self) -> functools._CacheInfo:
        return functools._CacheInfo(self.hits, self.misses, self.maxsize, len(self.entries))

    def cache_clear(self) -> None:
        self.entries.clear()
        self.hits = self.misses = 0


def reads_cache(maxsize: int = 32) -> Callable[[F], F]:
    """A cache for ``fn(scenario, *args, **kwargs)`` keyed by the scenario keys ``fn`` read.

    A call hits an entry when its other arguments are equal and the scenario holds the same
    values at every key the entry's computation read (and the same name): the computation
    depends only on what it read, so it would give the same value.  So a check re-run under a
    reading that changes only keys the computation never reads (``sim.*`` for a certified
    enumeration of the potential) reuses the value.  The keys are added to the enclosing
    :func:`record_reads` block on a hit as on a miss.  The value must not hold the scenario
    (a hit hands it to another scenario object) and must not be mutated by callers.

    Examples
    --------
    >>> import dataclasses
    >>> from apfcheck.scenario import load_scenario
    >>> @reads_cache(maxsize=4)
    ... def reach(s, scale):
    ...     return s.robots.max_speed * scale
    >>> s = load_scenario("paper")
    >>> other = dataclasses.replace(s, sim=dataclasses.replace(s.sim, dt=s.sim.dt / 2))
    >>> reach(s, 2.0) == reach(other, 2.0), reach.cache_info().hits  # dt was never read
    (True, 1)
    >>> with record_reads() as keys:
    ...     _ = reach(other, 2.0)
    >>> sorted(keys)
    ['robots.max_speed']
    """

    def decorate(fn: F) -> F:
        cache = _ReadsCache(maxsize)

        @functools.wraps(fn)
        def wrapper(scenario: Any, *args: Any, **kwargs: Any) -> Any:
            if not isinstance(scenario, _m.Scenario):
                return fn(scenario, *args, **kwargs)
            other = (args, tuple(sorted(kwargs.items())))
            found = None
            for k, (o, keys, fp, _) in enumerate(cache.entries):
                with _pause():
                    if o == other and _fingerprint(scenario, keys) == fp:
                        found = k
                        break
            if found is not None:
                cache.hits += 1
                cache.entries.append(cache.entries.pop(found))
                _, keys, _, value = cache.entries[-1]
            else:
                cache.misses += 1
                with record_reads() as read:
                    value = fn(scenario, *args, **kwargs)
                keys = tuple(sorted(read))
                cache.entries.append((other, keys, _fingerprint(scenario, keys), value))
                del cache.entries[:-maxsize]
            if _recording():
                _frames[-1].update(keys)
            return value

        return _registered(wrapper, fn, cache)

    return decorate


def cache_stats() -> dict[str, Any]:
    """Hits and misses of every :func:`traced_cache` and :func:`reads_cache` in this process,
    in all and by function (for ``benchmarks/``).

    Examples
    --------
    >>> sorted(cache_stats())
    ['by_function', 'caches', 'hits', 'misses']
    """
    infos = {name: c.cache_info() for name, c in _caches}
    return {"caches": len(infos), "hits": sum(i.hits for i in infos.values()),
            "misses": sum(i.misses for i in infos.values()),
            "by_function": {name: {"hits": i.hits, "misses": i.misses}
                            for name, i in sorted(infos.items())}}
