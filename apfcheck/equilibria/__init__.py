"""Certified equilibria of APF potentials: critical points, completeness, basins, joint space.

Lyapunov candidates and their certified regions of attraction are in
:mod:`apfcheck.equilibria.lyapunov`.

Method: README, "Certified equilibria"; output: docs/json.md. Computation only: figures are
drawn elsewhere from :func:`field_grid` data.
"""

from typing import TYPE_CHECKING

from apfcheck._lazy import lazy_exports

if TYPE_CHECKING:
    from apfcheck.equilibria.certify import (
        TYPES,
        CriticalPoint,
        EquilibriumReport,
        Ring,
        find_critical_points,
        krawczyk,
    )
    from apfcheck.equilibria.goals import resolve_goal, scenario_goals

__all__ = [
    "TYPES",
    "CriticalPoint",
    "EquilibriumReport",
    "Ring",
    "find_critical_points",
    "krawczyk",
    "resolve_goal",
    "scenario_goals",
]

# Imported on first use: importing the package (the CLI does) must stay cheap.
__getattr__, __dir__ = lazy_exports(__name__, {
    "TYPES": "apfcheck.equilibria.certify",
    "CriticalPoint": "apfcheck.equilibria.certify",
    "EquilibriumReport": "apfcheck.equilibria.certify",
    "Ring": "apfcheck.equilibria.certify",
    "find_critical_points": "apfcheck.equilibria.certify",
    "krawczyk": "apfcheck.equilibria.certify",
    "resolve_goal": "apfcheck.equilibria.goals",
    "scenario_goals": "apfcheck.equilibria.goals",
})
