"""Independent replays of trajectory witnesses.

:mod:`apfcheck.replay.reference` steps a scenario with plain numpy code written from the
paper's equations and the scenario's rules; :mod:`apfcheck.replay.flow` integrates the
continuous APF flow with :func:`scipy.integrate.solve_ivp`.  Neither imports the simulator's
kernels or its generated force, so a witness they reproduce does not rest on that code.
:class:`~apfcheck.replay.measured.Replayed` records what a replay measures of a violation.
"""

from apfcheck.replay.measured import REPLAY_TOLERANCE, Replayed
from apfcheck.replay.reference import ReferenceTrace, apf_velocity, reference_run

__all__ = ["REPLAY_TOLERANCE", "ReferenceTrace", "Replayed", "apf_velocity", "reference_run"]
