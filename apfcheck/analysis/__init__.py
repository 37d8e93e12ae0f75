"""Symbolic analyses that claims build on (bounds, identities, witness construction).

The certified (interval) analyses are in :mod:`apfcheck.equilibria`, Lyapunov candidates
included (:mod:`apfcheck.equilibria.lyapunov`).
"""
