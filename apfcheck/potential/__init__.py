"""APF potentials: SymPy builders (the source of truth) and their numpy/CasADi compilations."""

from apfcheck.potential.compile import CasadiPotential, NumpyPotential, sympy_to_casadi
from apfcheck.potential.symbolic import (
    JointPotentialModel,
    PotentialModel,
    Repeller,
    exact,
    repulsive_term,
    static_repellers,
)

__all__ = [
    "CasadiPotential",
    "JointPotentialModel",
    "NumpyPotential",
    "PotentialModel",
    "Repeller",
    "exact",
    "repulsive_term",
    "static_repellers",
    "sympy_to_casadi",
]
