"""``apfcheck region``'s enclosures contain the scenario's own field, for every family.

For a parameter box P and an arena box, the enclosure of grad U over (box x P) must contain
the float gradient of the model rebuilt at any parameter value in P, at any point of the box
(the navigation function: its scale-free map F, whose zeros and types the region certifies).
Points are kept ``MIN_RHO`` away from every pole and off the switching circles, where a float
evaluation may take either branch.
"""

import dataclasses
import math

import numpy as np
import sympy as sp
from hypothesis import assume, given
from hypothesis import strategies as st

from apfcheck.equilibria._codac import codac, interval_rounding
from apfcheck.potential import PotentialModel
from apfcheck.potential.families import navigation_scale_free_map
from apfcheck.scenario import parse
from apfcheck.sweep.region import region_model

MIN_RHO = 0.02
SLACK = 1e-9  # relative: the float gradient itself is rounded

BASE = {"name": "two-trees", "trees": [{"center": [0.1, -0.2], "radius": 0.05},
                                       {"center": [-0.35, 0.1], "radius": 0.05}],
        "robots": {"count": 1, "battery": [80]}, "dock": {"center": [0.8, -0.6]}}
FAMILIES = {
    "khatib": ({}, ("k_rep", "rho0")),
    "conic": ({"attractive": "conic"}, ("k_att", "k_rep")),
    "quadratic-conic": ({"attractive": "quadratic-conic", "switch_distance": 0.3},
                        ("k_att", "rho0")),
    "ge-cui": ({"repulsive": "ge-cui", "n": 2}, ("k_rep", "rho0")),
    "exponential": ({"repulsive": "exponential", "gain": 0.2, "length": 0.1}, ("k_att",)),
    "expression": ({"repulsive": "expression", "expression":
                    "piecewise(k_rep/2*(1/rho - 1/rho0)^2*(1 + d_goal), rho <= rho0, 0)"},
                   ("k_rep", "rho0")),
    "navigation-function": ({"repulsive": "navigation-function", "kappa": 2}, ("kappa",)),
}
RANGES = {"k_att": (0.5, 2.0), "k_rep": (0.1, 0.4), "rho0": (0.15, 0.3), "kappa": (1.0, 6.0)}
_MODELS: dict = {}


def _model(family):
    if family not in _MODELS:
        potential, names = FAMILIES[family]
        s = parse(dict(BASE, potential=potential))
        _MODELS[family] = (s, names, region_model(s, names))
    return _MODELS[family]


def _field_at(scenario, values, q, goal):
    pot = dataclasses.replace(scenario.potential, **values)
    s = dataclasses.replace(scenario, potential=pot)
    m = PotentialModel.from_scenario(s)
    if m.family.replaces_sum:
        x, y, gx, gy = m.symbols
        F = navigation_scale_free_map(m.family, x, y, gx, gy)
        f = sp.lambdify((x, y, gx, gy), F, "math")
        return np.array(f(*q, *goal), dtype=float), s
    return m.numpy.gradient(np.array(q), np.array(goal)), s


@st.composite
def cases(draw):
    family = draw(st.sampled_from(sorted(FAMILIES)))
    _, names = FAMILIES[family]
    box = {}
    for n in names:
        lo, hi = RANGES[n]
        a = draw(st.floats(lo, hi))
        w = draw(st.sampled_from([0.0, 1e-3, 0.05]))
        box[n] = (a, min(hi, a + w) if w else a)
    values = {n: draw(st.floats(*box[n])) for n in names}
    x = draw(st.floats(-0.95, 0.95))
    y = draw(st.floats(-0.95, 0.95))
    h = draw(st.sampled_from([1e-6, 1e-3, 0.05]))
    return family, box, values, (x, y), h


@given(cases())
def test_enclosure_contains_the_models_own_field(case):
    family, box, values, (x, y), h = case
    scenario, _, m = _model(family)
    goal = (0.8, -0.6)
    q = (x + h / 2, y + h / 2)
    rho0 = values.get("rho0", scenario.potential.rho0)
    for t in scenario.trees:
        d = math.hypot(q[0] - t.center[0], q[1] - t.center[1])
        assume(d > MIN_RHO + h and abs(d - rho0) > 1e-6)
        if family == "navigation-function":
            assume(d > t.radius + 1e-6)
    assume(math.hypot(q[0] - goal[0], q[1] - goal[1]) > 1e-6)
    want, _ = _field_at(scenario, values, q, goal)
    assume(np.all(np.isfinite(want)))
    with interval_rounding():
        X, Y = codac.Interval(x, x + h), codac.Interval(y, y + h)
        g = m.gradient(X, Y, goal, m.param_box(box))
        assert g is not None
        for i in range(2):
            tol = SLACK * max(1.0, abs(float(want[i])))
            assert g[i].lb() - tol <= want[i] <= g[i].ub() + tol, (family, i, g[i], want[i])
