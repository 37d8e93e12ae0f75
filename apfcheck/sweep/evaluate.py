"""What one sweep point computes: claims and measures of one validated scenario.

This module runs on Dask workers. It takes the point's scenario as TOML text (small, plain,
picklable, and exactly what the cache key hashes) and returns plain dicts, one per item, so
nothing but built-in types crosses the wire. It must not write files: the driver owns the
cache and the table.
"""

from __future__ import annotations

import time
from functools import lru_cache
from typing import Any

__all__ = ["MEASURES", "claims_by_id", "evaluate_point", "robustness_status", "scalar_evidence"]

#: The ``--measure`` values.
MEASURES = ("equilibria", "simulate", "basins")


@lru_cache(maxsize=1)
def claims_by_id() -> dict[str, Any]:
    """Every built-in claim (``collect_claims(None, include_builtin=True)``) by its id."""
    from apfcheck.claims import collect_claims

    return {c.spec.id: c for c in collect_claims(None, include_builtin=True)}


def robustness_status(result: Any) -> str:
    """The robustness status of a :class:`~apfcheck.claims.ClaimResult`, ``"not-assessed"``
    when the audit judged none.

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> robustness_status(SimpleNamespace(robustness=None))
    'not-assessed'
    >>> robustness_status(SimpleNamespace(robustness=SimpleNamespace(status="robust")))
    'robust'
    """
    return "not-assessed" if result.robustness is None else str(result.robustness.status)


def _claim(scenario, claim_id: str, settings) -> dict[str, Any]:
    from apfcheck.claims import run_claims

    collected = claims_by_id()[claim_id]
    audit = run_claims([collected], {scenario.name: scenario}, settings)
    outcome = audit.claims[0]
    result = outcome.result_for(scenario.name)
    if result is None:
        na = outcome.not_applicable_for(scenario.name)
        return {"status": "NOT_APPLICABLE", "robustness": "not-assessed",
                "message": _plain_text(na.reason if na is not None else "not run", 2000),
                "duration_s": 0.0}
    rec = {"status": result.status.value, "robustness": robustness_status(result),
           "message": _plain_text(result.message),
           "duration_s": round(result.duration_s, 6)}
    if result.corrected is not None:
        rec["corrected_status"] = result.corrected.status.value
    rec.update(scalar_evidence(result.evidence))
    return rec


def _plain_text(text: Any, limit: int = 300) -> str:
    """One line, control characters shown as escapes, at most ``limit`` characters: what a
    cache record may hold (:func:`apfcheck.sweep.schema.check_record`)."""
    from apfcheck.textsafe import terminal_safe

    return terminal_safe(" ".join(str(text).split()))[:limit]


def scalar_evidence(evidence: Any) -> dict[str, float | None]:
    """The top-level numeric evidence of a result, as ``evidence.KEY`` -> float.

    These are the claim's own key measures at the point (e.g. the minimum barrier value of
    an episode); nested values, strings and booleans stay in the report. A value that is not
    finite (an infinite distance when there is no pair) is None, as in simulate's summary.

    Examples
    --------
    >>> scalar_evidence({"dt": 1, "min_h": -0.5, "note": "x", "ok": True, "d": {"a": 1},
    ...                  "gap": float("inf")})
    {'evidence.dt': 1.0, 'evidence.min_h': -0.5, 'evidence.gap': None}
    """
    import math

    if not isinstance(evidence, dict):
        return {}
    out: dict[str, float | None] = {}
    for k, v in evidence.items():
        if isinstance(v, int | float) and not isinstance(v, bool):
            try:
                f = float(v)
            except OverflowError:  # an int past the float range
                f = math.inf
            out[f"evidence.{k}"] = f if math.isfinite(f) else None
    return out


def _equilibria(scenario, settings) -> dict[str, Any]:
    import numpy as np

    from apfcheck.equilibria import find_critical_points, scenario_goals
    from apfcheck.equilibria.basins import goal_radius, is_goal_like

    false_minima = saddles = others = 0
    complete = True
    refuted_goals: list[str] = []
    per_goal: dict[str, Any] = {}
    for spec, goal in scenario_goals(scenario):
        rep = find_critical_points(scenario, goal, settings=settings)
        complete = complete and rep.complete
        # A minimum or ring of minima within the goal's ball (a fire's extinguishing range,
        # the dock's radius) is where a robot sent there succeeds: not a false minimum.
        g, r = np.asarray(goal, float), goal_radius(scenario, goal)
        mins = [cp for cp in rep.others() if (cp.ring is not None or cp.type == "minimum")
                and cp.certified and cp.revalidated and not is_goal_like(cp, g, r)]
        false_minima += len(mins)
        saddles += sum(cp.type == "saddle" for cp in rep.others())
        others += len(rep.others())
        if mins:
            refuted_goals.append(spec)
        # Per goal too (Theorem 1 is a statement per goal): <goal>.no_false_minimum.
        per_goal[f"{spec}.no_false_minimum"] = (
            "REFUTED" if mins else ("PROVED" if rep.complete else "INCONCLUSIVE"))
        per_goal[f"{spec}.false_minima"] = len(mins)
    # "No false minimum for any goal": a certified, re-validated minimum (or ring of minima)
    # outside the goal's ball refutes it; a complete enumeration without one proves it.
    status = "REFUTED" if refuted_goals else ("PROVED" if complete else "INCONCLUSIVE")
    return {"no_false_minimum": status, "false_minima": false_minima, "saddles": saddles,
            "other_critical_points": others, "complete": complete,
            "goals_with_false_minimum": ",".join(refuted_goals), **per_goal}


def _simulate(scenario, settings) -> dict[str, Any]:
    from apfcheck.sim import simulate

    summary = simulate(scenario).summary()
    batteries = [r["min_battery"] for r in summary["robots"]]
    return {"steps_run": summary["steps_run"],
            "fires_out": sum(s is not None for s in summary["fires_out_step"]),
            "collisions": len(summary["collisions"]),
            "tree_collisions": len(summary["tree_collisions"]),
            "depleted": len(summary["depleted"]),
            "min_robot_distance": summary["min_robot_distance"],
            "min_battery": min(batteries) if batteries else None}


def _basins(scenario, settings) -> dict[str, Any]:
    import math

    from apfcheck.equilibria import find_critical_points, scenario_goals
    from apfcheck.equilibria.basins import basins

    n = int(min(41, max(9, math.sqrt(settings.search_samples) / 4)))
    fractions = []
    for _, goal in scenario_goals(scenario):
        rep = find_critical_points(scenario, goal, settings=settings)
        fractions.append(basins(scenario, goal, n=n, report=rep,
                                max_steps=settings.basin_flow_steps,
                                saddle_check_horizon=settings.saddle_check_horizon
                                ).goal_fraction)
    return {"min_goal_fraction": min(fractions) if fractions else None,
            "mean_goal_fraction": sum(fractions) / len(fractions) if fractions else None,
            "grid": f"{n}x{n}"}


_MEASURE_FUNCS = {"equilibria": _equilibria, "simulate": _simulate, "basins": _basins}


def evaluate_point(toml_text: str, items: tuple[str, ...], settings) -> dict[str, dict]:
    """Run every item (``claim:ID`` or ``measure:NAME``) on the scenario in ``toml_text``.

    A crash inside one item becomes that item's ``ERROR`` record; the others still run.

    Examples
    --------
    >>> from apfcheck.scenario import dumps_scenario, parse
    >>> from apfcheck.settings import get_profile
    >>> text = dumps_scenario(parse({"name": "open", "robots": {"count": 1, "battery": [80]}}))
    >>> out = evaluate_point(text, ("measure:equilibria",), get_profile("quick"))
    >>> out["measure:equilibria"]["no_false_minimum"]
    'PROVED'
    >>> out["measure:equilibria"]["dock.no_false_minimum"]  # and per goal (here only the dock)
    'PROVED'
    """
    from apfcheck.scenario import loads_scenario

    scenario = loads_scenario(toml_text)
    out: dict[str, dict] = {}
    for item in items:
        kind, _, name = item.partition(":")
        t0 = time.perf_counter()
        try:
            if kind == "claim":
                rec = _claim(scenario, name, settings)
            else:
                rec = _MEASURE_FUNCS[name](scenario, settings)
        except Exception as exc:  # one failing item must not lose the point's other items
            rec = {"status": "ERROR", "message": _plain_text(f"{type(exc).__name__}: {exc}")}
        rec["duration_s"] = round(time.perf_counter() - t0, 6)
        out[item] = rec
    return out
