"""Scenarios: validated frozen dataclasses, TOML load/dump, and the shipped presets."""

from apfcheck.scenario.io import (
    PRESETS,
    dumps_scenario,
    initial_positions,
    load_scenario,
    loads_scenario,
    parse,
)
from apfcheck.scenario.model import (
    Arena,
    Checks,
    Dock,
    Energy,
    Fire,
    FireRules,
    Potential,
    Robots,
    Scenario,
    Sim,
    Tree,
)

__all__ = [
    "PRESETS",
    "Arena",
    "Checks",
    "Dock",
    "Energy",
    "Fire",
    "FireRules",
    "Potential",
    "Robots",
    "Scenario",
    "Sim",
    "Tree",
    "dumps_scenario",
    "initial_positions",
    "load_scenario",
    "loads_scenario",
    "parse",
]
