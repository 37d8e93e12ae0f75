"""Claim declarations: the ``@claim`` decorator, its :class:`ClaimSpec`, and the context a claim
receives.

``@claim`` only attaches metadata, the way pytest's ``store_mark`` does; it never runs the
claim, imports solvers or reads scenarios.  Collection and running live in ``collect.py`` and
``runner.py``.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import KW_ONLY, dataclass
from typing import TYPE_CHECKING, Any, Literal, TypeVar

from apfcheck.errors import InvalidArgument
from apfcheck.settings import Settings

if TYPE_CHECKING:
    import numpy as np

    from apfcheck.scenario import Scenario

__all__ = [
    "CLAIM_ATTRIBUTE",
    "CLAIM_KINDS",
    "ClaimContext",
    "ClaimSpec",
    "claim",
    "get_claim_spec",
    "need_tokens",
    "unmet_needs",
]

#: Attribute under which ``@claim`` stores the :class:`ClaimSpec` on the function.
CLAIM_ATTRIBUTE = "__apfcheck_claim__"

_ID_PATTERN = re.compile(r"[a-z0-9][a-z0-9._-]*")
_ROBOTS_PATTERN = re.compile(r"robots>=([1-9][0-9]{0,3})")

#: ``"paper"``: what the source states, in its own scope; ``"finding"``: apfcheck's own finding
#: about the model (a property the source never states).
CLAIM_KINDS = ("paper", "finding")

F = TypeVar("F", bound=Callable[..., Any])


def need_tokens() -> tuple[str, ...]:
    """Every token ``needs=`` accepts (``robots>=N`` stands for any N from 1 to 9999).

    Examples
    --------
    >>> "fires" in need_tokens() and "preset:paper" in need_tokens()
    True
    """
    # The allowed values live with the scenario model (imported on first use, not at import),
    # so a new dynamics, filter or potential family there extends the vocabulary by itself.
    from apfcheck.scenario.io import PRESETS
    from apfcheck.scenario.model import ATTRACTIVE_FAMILIES, DYNAMICS, FILTERS, REPULSIVE_FAMILIES

    return (
        "fires", "trees", "robots>=N", "lyapunov",
        *(f"dynamics:{d}" for d in DYNAMICS),
        "filter", *(f"filter:{f}" for f in FILTERS if f != "none"),
        *(f"repulsive:{r}" for r in REPULSIVE_FAMILIES),
        *(f"attractive:{a}" for a in ATTRACTIVE_FAMILIES),
        *(f"preset:{p}" for p in PRESETS),
    )


def _check_needs(needs: object) -> tuple[str, ...]:
    if isinstance(needs, str):
        # A bare token would silently iterate as characters; ask for the tuple instead.
        raise InvalidArgument(f"needs must be a tuple of tokens, got needs={needs!r} "
                              f"(write needs=({needs!r},))")
    if not isinstance(needs, Sequence):
        raise InvalidArgument(f"needs must be a tuple of tokens, got needs={needs!r}")
    tokens = tuple(needs)
    known = need_tokens()
    for token in tokens:
        if not isinstance(token, str) or not (
            token in known or _ROBOTS_PATTERN.fullmatch(token)
        ):
            raise InvalidArgument(
                f"needs: unknown token {token!r} (known: {', '.join(known)})"
            )
    if len(set(tokens)) != len(tokens):
        raise InvalidArgument(f"needs lists a token twice, got needs={tokens!r}")
    return tokens


def unmet_needs(needs: Sequence[str], scenario: Scenario) -> tuple[tuple[str, str], ...]:
    """Return the needs ``scenario``'s content does not meet, each as ``(token, reason)``.

    Only the loaded content counts, never the scenario's name: ``preset:paper`` holds only
    for the shipped preset loaded by name (``Scenario.preset``).

    Parameters
    ----------
    needs
        Tokens, as validated by :class:`ClaimSpec` (see :func:`need_tokens`).
    scenario
        A loaded :class:`~apfcheck.scenario.Scenario`.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario, parse
    >>> unmet_needs(("fires", "preset:paper"), load_scenario("paper"))
    ()
    >>> lone = parse({"name": "paper", "robots": {"count": 1, "battery": [80]}})
    >>> for token, reason in unmet_needs(("fires", "robots>=2", "preset:paper"), lone):
    ...     print(reason)
    needs fires: the scenario has none
    needs robots>=2: the scenario has 1 robot
    needs preset:paper: the scenario (named 'paper') was not loaded as the shipped preset 'paper'
    """
    out = []
    for token in needs:
        reason = _unmet(token, scenario)
        if reason is not None:
            out.append((token, f"needs {token}: {reason}"))
    return tuple(out)


def _unmet(token: str, s: Scenario) -> str | None:
    """Why ``s`` does not meet ``token``, or None when it does."""
    if token in ("fires", "trees"):
        return None if getattr(s, token) else "the scenario has none"
    if token == "lyapunov":
        return None if s.lyapunov else "the scenario has no [[lyapunov]] table"
    robots = _ROBOTS_PATTERN.fullmatch(token)
    if robots:
        n, have = int(robots.group(1)), s.robots.count
        return None if have >= n else f"the scenario has {have} robot{'s' * (have != 1)}"
    kind, _, value = token.partition(":")
    if kind == "dynamics":
        got = s.robots.dynamics
        return None if got == value else f"the scenario's robots.dynamics is {got!r}"
    if kind == "filter":
        got = s.sim.filter
        ok = got != "none" if not value else got == value
        return None if ok else f"the scenario's sim.filter is {got!r}"
    if kind in ("repulsive", "attractive"):
        got = getattr(s.potential, kind)
        return None if got == value else f"the scenario's potential.{kind} is {got!r}"
    if kind == "preset":
        got = s.preset
        if got == value:
            return None
        if got is not None:
            return f"the scenario is the shipped preset {got!r}"
        source = s.source
        # Say so when the name alone would have misled: only the loader's identity counts.
        named = f" (named {s.name!r})" if s.name == value else ""
        if source:
            return f"the scenario is the file {source!r}{named}, not the shipped preset {value!r}"
        return f"the scenario{named} was not loaded as the shipped preset {value!r}"
    raise InvalidArgument(f"needs: unknown token {token!r}")  # validated up front


@dataclass(frozen=True)
class ClaimSpec:
    """Metadata of one claim.

    Parameters
    ----------
    id
        Stable identifier, lower case: ``[a-z0-9][a-z0-9._-]*``, e.g. ``thm1.convergence``.
    source
        Where the claim is made: section and equation, e.g. ``"§2.1.1 Theorem 1"``.
    statement
        The claim in words, as the source makes it.
    needs
        What a scenario's content must have for the claim to apply, as tokens (all must
        hold): ``"fires"``, ``"trees"``, ``"robots>=2"`` (any ``robots>=N``),
        ``"dynamics:unicycle"``, ``"dynamics:single_integrator"``, ``"filter"`` (any filter
        but none), ``"filter:robotarium"``, ``"filter:cbf"``, ``"repulsive:khatib"``,
        ``"attractive:quadratic"``, ``"preset:paper"``, ``"preset:paper-code"`` (the shipped
        preset loaded by name, never a file that calls itself so).  On a scenario that lacks
        one, the claim does not run and the report says which need is missing.  Empty (the
        default): the claim applies to every scenario.
    scenarios
        Only ``"any"`` is accepted, for claim files written before ``needs``.  Scenario names
        decide nothing: a tuple of names is rejected with a pointer to ``needs``.
    timeout_s
        Time limit for one scenario; None uses the profile's ``claim_timeout_s``.
    kind
        ``"paper"`` (default: a statement the source makes) or ``"finding"`` (apfcheck's own
        finding, which the source never states); reports keep the two apart.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> spec = ClaimSpec("eq2.form", "§1.5 eq. 2", "U_rep is as written", needs=("trees",))
    >>> spec.unmet_needs(load_scenario("paper"))
    ()
    >>> ClaimSpec("Eq2", "§1.5", "x")
    Traceback (most recent call last):
    ...
    apfcheck.errors.InvalidArgument: id must match [a-z0-9][a-z0-9._-]*, got id='Eq2'
    >>> ClaimSpec("a.b", "§1.5", "x", scenarios=("paper",))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    apfcheck.errors.InvalidArgument: scenarios=('paper',): claims apply by content, ...
    """

    id: str
    source: str
    statement: str
    _: KW_ONLY
    needs: tuple[str, ...] = ()
    scenarios: Literal["any"] = "any"
    timeout_s: float | None = None
    kind: Literal["paper", "finding"] = "paper"

    def __post_init__(self) -> None:
        if self.kind not in CLAIM_KINDS or not isinstance(self.kind, str):
            raise InvalidArgument(
                f"kind must be one of {', '.join(map(repr, CLAIM_KINDS))}, got kind={self.kind!r}"
            )
        if not isinstance(self.id, str) or not _ID_PATTERN.fullmatch(self.id):
            raise InvalidArgument(f"id must match {_ID_PATTERN.pattern}, got id={self.id!r}")
        for name in ("source", "statement"):
            value = getattr(self, name)
            if not isinstance(value, str) or not value.strip():
                raise InvalidArgument(f"{name} must be a non-empty str, got {name}={value!r}")
        object.__setattr__(self, "scenarios", _check_scenarios(self.scenarios))
        object.__setattr__(self, "needs", _check_needs(self.needs))
        t = self.timeout_s
        if t is not None and (
            isinstance(t, bool) or not isinstance(t, int | float) or not math.isfinite(t) or t <= 0
        ):
            raise InvalidArgument(
                f"timeout_s must be a positive number or None, got timeout_s={t!r}"
            )

    def unmet_needs(self, scenario: Scenario) -> tuple[tuple[str, str], ...]:
        """Return ``(token, reason)`` for each need ``scenario`` does not meet (see
        :func:`unmet_needs`); empty when the claim applies."""
        return unmet_needs(self.needs, scenario)


def _check_scenarios(scenarios: object) -> Literal["any"]:
    if scenarios == "any":
        return "any"
    names = scenarios if isinstance(scenarios, list | tuple) else None
    presets = [n for n in names or () if n in ("paper", "paper-code")]
    hint = (f"; for the shipped preset write needs=('preset:{presets[0]}',)" if len(presets) == 1
            else "; for a shipped preset write needs=('preset:paper',) or "
                 "needs=('preset:paper-code',)")
    raise InvalidArgument(
        f"scenarios={scenarios!r}: claims apply by content, not by scenario name; declare "
        f"what the claim needs with needs=(...) (e.g. needs=('fires', 'robots>=2')){hint}"
    )


def claim(
    *,
    id: str,
    source: str,
    statement: str,
    needs: Sequence[str] = (),
    scenarios: Literal["any"] = "any",
    timeout_s: float | None = None,
    kind: Literal["paper", "finding"] = "paper",
) -> Callable[[F], F]:
    """Declare a claim: attach a :class:`ClaimSpec` to the decorated function.

    The function is returned unchanged and nothing runs at import time.  It will be called as
    ``f(ctx)`` with a :class:`ClaimContext` and must return a
    :class:`~apfcheck.claims.Verdict`, on every scenario whose content meets ``needs``.

    Parameters
    ----------
    id, source, statement, needs, scenarios, timeout_s, kind
        See :class:`ClaimSpec`.  The arguments are validated when the decorator is built.

    Raises
    ------
    InvalidArgument
        If an argument is invalid (an unknown ``needs`` token is named), or the function
        already carries a claim.

    Examples
    --------
    >>> @claim(id="demo.trivial", source="nowhere", statement="1 + 1 = 2", needs=("fires",))
    ... def check_trivial(ctx):
    ...     raise AssertionError("never called by the decorator")
    >>> get_claim_spec(check_trivial).needs
    ('fires',)
    >>> claim(id="demo.x", source="s", statement="t", needs=("fire",))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    apfcheck.errors.InvalidArgument: needs: unknown token 'fire' (known: fires, trees, ...)
    """
    spec = ClaimSpec(
        id, source, statement, needs=tuple(needs) if not isinstance(needs, str) else needs,
        scenarios=scenarios, timeout_s=timeout_s,  # type: ignore[arg-type]
        kind=kind,
    )

    def attach(func: F) -> F:
        if not callable(func):
            raise InvalidArgument(f"@claim decorates a function, got {func!r}")
        if getattr(func, CLAIM_ATTRIBUTE, None) is not None:
            raise InvalidArgument(
                f"{getattr(func, '__name__', func)!r} already carries claim "
                f"{getattr(func, CLAIM_ATTRIBUTE).id!r}; one function declares one claim"
            )
        setattr(func, CLAIM_ATTRIBUTE, spec)
        return func

    return attach


def get_claim_spec(obj: object) -> ClaimSpec | None:
    """Return the :class:`ClaimSpec` attached by ``@claim``, or None."""
    spec = getattr(obj, CLAIM_ATTRIBUTE, None)
    return spec if isinstance(spec, ClaimSpec) else None


@dataclass(frozen=True)
class ClaimContext:
    """What a claim function receives for one scenario.

    Parameters
    ----------
    scenario
        The scenario the claim is checked on.
    settings
        Budgets of this run (profile, seed, search samples, time limit).
    scenarios
        Every scenario of this run by name.  Names are user text: to find a shipped preset,
        test ``Scenario.preset``, never the name.

    Examples
    --------
    >>> from apfcheck.settings import get_profile
    >>> ctx = ClaimContext(scenario=None, settings=get_profile("ci"), scenarios={})
    >>> float(ctx.rng().random()) == float(ctx.rng().random())  # a fresh generator each call
    True
    """

    scenario: Scenario
    settings: Settings
    scenarios: Mapping[str, Scenario]

    def __post_init__(self) -> None:
        if not isinstance(self.settings, Settings):
            raise InvalidArgument(f"settings must be a Settings, got settings={self.settings!r}")
        if not isinstance(self.scenarios, Mapping):
            raise InvalidArgument(f"scenarios must be a mapping, got scenarios={self.scenarios!r}")

    def rng(self) -> np.random.Generator:
        """Return a new ``numpy.random.default_rng(settings.seed)``.

        Each call starts the same stream, so a claim's draws do not depend on which other
        claims ran before it.
        """
        import numpy as np

        return np.random.default_rng(self.settings.seed)

