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

__all__ = ["CLAIM_ATTRIBUTE", "ClaimContext", "ClaimSpec", "claim", "get_claim_spec"]

#: Attribute under which ``@claim`` stores the :class:`ClaimSpec` on the function.
CLAIM_ATTRIBUTE = "__apfcheck_claim__"

_ID_PATTERN = re.compile(r"[a-z0-9][a-z0-9._-]*")
_DEFAULT_SCENARIOS = ("paper", "paper-code")

F = TypeVar("F", bound=Callable[..., Any])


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
    scenarios
        ``"any"`` (every scenario, user files included) or a tuple of scenario names the
        claim applies to.
    timeout_s
        Time limit for one scenario; None uses the profile's ``claim_timeout_s``.

    Examples
    --------
    >>> spec = ClaimSpec("eq2.form", "§1.5 eq. 2", "U_rep is as written", scenarios=("paper",))
    >>> spec.applies_to("paper"), spec.applies_to("paper-code")
    (True, False)
    >>> ClaimSpec("Eq2", "§1.5", "x")
    Traceback (most recent call last):
    ...
    apfcheck.errors.InvalidArgument: id must match [a-z0-9][a-z0-9._-]*, got id='Eq2'
    """

    id: str
    source: str
    statement: str
    _: KW_ONLY
    scenarios: tuple[str, ...] | Literal["any"] = _DEFAULT_SCENARIOS
    timeout_s: float | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.id, str) or not _ID_PATTERN.fullmatch(self.id):
            raise InvalidArgument(f"id must match {_ID_PATTERN.pattern}, got id={self.id!r}")
        for name in ("source", "statement"):
            value = getattr(self, name)
            if not isinstance(value, str) or not value.strip():
                raise InvalidArgument(f"{name} must be a non-empty str, got {name}={value!r}")
        object.__setattr__(self, "scenarios", _check_scenarios(self.scenarios))
        t = self.timeout_s
        if t is not None and (
            isinstance(t, bool) or not isinstance(t, int | float) or not math.isfinite(t) or t <= 0
        ):
            raise InvalidArgument(
                f"timeout_s must be a positive number or None, got timeout_s={t!r}"
            )

    def applies_to(self, scenario_name: str) -> bool:
        """Return whether the claim is checked on the scenario called ``scenario_name``."""
        return self.scenarios == "any" or scenario_name in self.scenarios


def _check_scenarios(scenarios: object) -> tuple[str, ...] | Literal["any"]:
    if scenarios == "any":
        return "any"
    if isinstance(scenarios, str):
        # A bare name would silently iterate as characters; ask for the tuple instead.
        raise InvalidArgument(
            f"scenarios must be 'any' or a tuple of names, got scenarios={scenarios!r} "
            f"(write scenarios=({scenarios!r},))"
        )
    if not isinstance(scenarios, Sequence) or not scenarios:
        raise InvalidArgument(
            f"scenarios must be 'any' or a non-empty tuple of names, got scenarios={scenarios!r}"
        )
    names = tuple(scenarios)
    for name in names:
        if not isinstance(name, str) or not name.strip():
            raise InvalidArgument(f"scenario names must be non-empty str, got {name!r}")
    if len(set(names)) != len(names):
        raise InvalidArgument(f"scenarios lists a name twice, got scenarios={names!r}")
    return names


def claim(
    *,
    id: str,
    source: str,
    statement: str,
    scenarios: Sequence[str] | Literal["any"] = _DEFAULT_SCENARIOS,
    timeout_s: float | None = None,
) -> Callable[[F], F]:
    """Declare a claim: attach a :class:`ClaimSpec` to the decorated function.

    The function is returned unchanged and nothing runs at import time.  It will be called as
    ``f(ctx)`` with a :class:`ClaimContext` and must return a
    :class:`~apfcheck.claims.Verdict`.

    Parameters
    ----------
    id, source, statement, scenarios, timeout_s
        See :class:`ClaimSpec`.  The arguments are validated when the decorator is built.

    Raises
    ------
    InvalidArgument
        If an argument is invalid, or the function already carries a claim.

    Examples
    --------
    >>> @claim(id="demo.trivial", source="nowhere", statement="1 + 1 = 2", scenarios="any")
    ... def check_trivial(ctx):
    ...     raise AssertionError("never called by the decorator")
    >>> get_claim_spec(check_trivial).id
    'demo.trivial'
    """
    spec = ClaimSpec(
        id, source, statement, scenarios=scenarios, timeout_s=timeout_s  # type: ignore[arg-type]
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
        Every scenario of this run by name, so a claim can compare e.g. paper and paper-code.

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

