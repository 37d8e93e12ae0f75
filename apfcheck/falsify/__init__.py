"""Falsification: Hypothesis strategies for scenarios and a shrinking counterexample search.

>>> from apfcheck.falsify import PROPERTIES
>>> "tree_entry" in PROPERTIES
True
"""

from apfcheck.falsify.search import (
    PROPERTIES,
    Counterexample,
    FalsifyResult,
    falsify,
    write_counterexample,
)
from apfcheck.falsify.strategies import VARY, scenarios

__all__ = [
    "PROPERTIES",
    "VARY",
    "Counterexample",
    "FalsifyResult",
    "falsify",
    "scenarios",
    "write_counterexample",
]
