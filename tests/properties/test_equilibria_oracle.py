"""Random scenarios (trees, both distance modes, goals near obstacles): the certified listing
equals what an independent computation finds, positions within 1e-6 and the same types.

The oracle is written here by hand from eq. (1)-(2) (no SymPy, no codac): a dense grid of
Newton starts with central-difference Jacobians, types from the eigenvalues.
"""

import math
import tomllib

import numpy as np
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from apfcheck.equilibria import find_critical_points
from apfcheck.scenario import dumps_scenario, load_scenario, parse

BASE = tomllib.loads(dumps_scenario(load_scenario("paper")))


def _grad(q, goal, trees, off):
    g = q - goal
    for c in trees:
        d = q - c
        r = np.hypot(d[..., 0], d[..., 1])
        rho = r - off
        inside = (rho > 0) & (rho <= 0.2)
        safe = np.where(inside, rho, 1.0)
        coef = np.where(inside, -0.3 * (1 / safe - 5) / safe**2 / np.where(r > 0, r, 1), 0.0)
        g = g + coef[..., None] * d
    return g


def _jac(q, goal, trees, off, h=1e-7):
    ex, ey = np.array([h, 0.0]), np.array([0.0, h])
    jx = (_grad(q + ex, goal, trees, off) - _grad(q - ex, goal, trees, off)) / (2 * h)
    jy = (_grad(q + ey, goal, trees, off) - _grad(q - ey, goal, trees, off)) / (2 * h)
    return np.stack([jx, jy], -1)


def _oracle(goal, trees, off):
    xs = np.linspace(-0.99, 0.99, 90)
    q = np.stack(np.meshgrid(xs, xs), -1).reshape(-1, 2)
    for _ in range(60):
        g = _grad(q, goal, trees, off)
        J = _jac(q, goal, trees, off)
        with np.errstate(all="ignore"):
            step = np.linalg.solve(J + 1e-300, g[..., None])[..., 0]
        step = np.where(np.isfinite(step), step, 0)
        n = np.linalg.norm(step, axis=1, keepdims=True)
        q = np.clip(q - step * np.minimum(1, 0.05 / np.maximum(n, 1e-300)), -1, 1)
    g = np.linalg.norm(_grad(q, goal, trees, off), axis=1)
    ok = g < 1e-9
    for c in trees:
        ok &= np.hypot(*(q - c).T) > off + 1e-3
    found = []
    for p in q[ok]:
        if all(np.linalg.norm(p - f) > 1e-5 for f in found):
            found.append(p)
    out = []
    for p in found:
        J = _jac(p, goal, trees, off)
        e = np.linalg.eigvalsh(0.5 * (J + J.T))
        kind = "minimum" if e[0] > 0 else ("maximum" if e[1] < 0 else "saddle")
        out.append((p, kind))
    return out


trees_st = st.lists(st.tuples(st.floats(-0.6, 0.6), st.floats(-0.6, 0.6)), min_size=1,
                    max_size=3)


@settings(max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(trees=trees_st, distance=st.sampled_from(["center", "surface"]),
       goal_near=st.booleans(), gx=st.floats(-0.8, 0.8), gy=st.floats(-0.8, 0.8),
       angle=st.floats(0, 2 * math.pi))
def test_certified_listing_equals_independent_oracle(trees, distance, goal_near, gx, gy, angle):
    off = 0.105 if distance == "surface" else 0.0
    trees = [np.round(c, 4) for c in trees]
    for i, a in enumerate(trees):
        for b in trees[i + 1:]:
            assume(np.linalg.norm(np.subtract(a, b)) > 2 * off + 0.05)
    if goal_near:
        c = trees[0]
        gx, gy = c[0] + (off + 0.15) * math.cos(angle), c[1] + (off + 0.15) * math.sin(angle)
    goal = np.round([gx, gy], 4)
    assume(all(np.linalg.norm(goal - c) > off + 0.02 for c in trees))
    assume(np.all(np.abs(goal) < 0.95))
    doc = dict(BASE, name="random", trees=[{"center": list(map(float, c)), "radius": 0.05}
                                           for c in trees])
    doc["potential"] = dict(BASE["potential"], distance=distance)
    s = parse(doc)
    rep = find_critical_points(s, tuple(map(float, goal)), revalidate=False)
    assume(rep.outer_winding is not None)  # a critical point on the arena edge: out of scope
    assert rep.complete and rep.index_sum == rep.boundary_winding, rep.notes
    mine = [(np.array(cp.point), cp.type) for cp in rep.critical_points]
    theirs = _oracle(goal, [np.array(c) for c in trees], off)
    assert len(mine) == len(theirs), (mine, theirs)
    for p, kind in theirs:
        match = [m for m in mine if np.linalg.norm(m[0] - p) < 1e-6]
        assert len(match) == 1 and match[0][1] == kind, (p, kind, mine)
