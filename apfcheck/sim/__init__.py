"""The batched firefighting simulator: state arrays (B, N, ...), a compiled step, monitors.

>>> from apfcheck.scenario import load_scenario
>>> from apfcheck.sim import simulate
>>> simulate(load_scenario("paper"), steps=3).steps_run
3
"""

from apfcheck.sim.allocation import nearest_energy_assignment
from apfcheck.sim.controller import FilterOutcome, apf_force, apply_filter
from apfcheck.sim.loop import simulate, simulate_batch, with_overrides
from apfcheck.sim.result import Event, Extremum, SimResult
from apfcheck.sim.state import EventKind, Mode

__all__ = [
    "Event",
    "EventKind",
    "Extremum",
    "FilterOutcome",
    "Mode",
    "SimResult",
    "apf_force",
    "apply_filter",
    "nearest_energy_assignment",
    "simulate",
    "simulate_batch",
    "with_overrides",
]
