"""Certified equilibria of APF potentials: critical points, completeness, basins, joint space.

See DESIGN.md, "Certification of equilibria". Computation only: figures are drawn elsewhere
from :func:`field_grid` data.
"""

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
