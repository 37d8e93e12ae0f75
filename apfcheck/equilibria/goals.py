"""Goal specifications ``fire:K``, ``dock`` and ``X,Y``, and the goals a scenario defines."""

from __future__ import annotations

import math

from apfcheck.errors import InvalidArgument

__all__ = ["resolve_goal", "scenario_goals"]


def resolve_goal(scenario, spec: str) -> tuple[float, float]:
    """The goal position that ``spec`` names in ``scenario``.

    Parameters
    ----------
    scenario
        A validated :class:`~apfcheck.scenario.Scenario`.
    spec
        ``"fire:K"`` (1-based fire index), ``"dock"``, or ``"X,Y"`` (two finite numbers).

    Raises
    ------
    InvalidArgument
        If ``spec`` is malformed, names a fire that does not exist, or is not finite.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> s = load_scenario("paper")
    >>> resolve_goal(s, "fire:2"), resolve_goal(s, "dock"), resolve_goal(s, "0.1, -0.2")
    ((0.0, -0.5), (0.9, -0.9), (0.1, -0.2))
    >>> resolve_goal(s, "fire:9")
    Traceback (most recent call last):
    ...
    apfcheck.errors.InvalidArgument: goal: fire index must be 1..3, got goal='fire:9'
    """
    if not isinstance(spec, str) or not spec.strip():
        raise InvalidArgument(f"goal: expected fire:K, dock or X,Y, got goal={spec!r}")
    text = spec.strip()
    if text == "dock":
        return (float(scenario.dock.center[0]), float(scenario.dock.center[1]))
    if text.startswith("fire:"):
        try:
            k = int(text[5:])
        except ValueError:
            raise InvalidArgument(f"goal: fire index must be an integer, got goal={spec!r}"
                                  ) from None
        if not 1 <= k <= len(scenario.fires):
            raise InvalidArgument(f"goal: fire index must be 1..{len(scenario.fires)}, "
                                  f"got goal={spec!r}")
        c = scenario.fires[k - 1].center
        return (float(c[0]), float(c[1]))
    parts = text.split(",")
    if len(parts) != 2:
        raise InvalidArgument(f"goal: expected fire:K, dock or X,Y, got goal={spec!r}")
    try:
        x, y = (float(p) for p in parts)
    except ValueError:
        raise InvalidArgument(f"goal: expected fire:K, dock or X,Y, got goal={spec!r}") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise InvalidArgument(f"goal: coordinates must be finite, got goal={spec!r}")
    return (x, y)


def scenario_goals(scenario) -> tuple[tuple[str, tuple[float, float]], ...]:
    """Every goal a robot of ``scenario`` is sent to: each fire, then the dock.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> [name for name, _ in scenario_goals(load_scenario("paper"))]
    ['fire:1', 'fire:2', 'fire:3', 'dock']
    """
    specs = [f"fire:{k + 1}" for k in range(len(scenario.fires))] + ["dock"]
    return tuple((s, resolve_goal(scenario, s)) for s in specs)
