"""Hypothesis properties of the safety filter: feasibility of its output, optimality (KKT),
exact pruning, agreement with independent solvers, and closed-loop safety."""

import numpy as np
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize, nnls

from apfcheck.cbf import safety_filter
from apfcheck.cbf.closed_loop import closed_loop


@st.composite
def scenes(draw, *, max_robots=8, with_extras=True):
    """Safe configurations: N robots, nominal inputs, optional obstacles/bounds/speed bound."""
    n = draw(st.integers(1, max_robots))
    seed = draw(st.integers(0, 2**32 - 1))
    rng = np.random.default_rng(seed)
    d_min = draw(st.sampled_from([0.05, 0.11, 0.17]))
    side = 0.3 + 0.15 * np.sqrt(n)
    obstacles = None
    if with_extras and draw(st.booleans()):
        obstacles = np.array([[rng.uniform(-side, side), rng.uniform(-side, side), 0.08]])
    pts = []
    for _ in range(400):
        q = rng.uniform(-side, side, 2)
        if all(np.hypot(*(q - p)) > d_min * 1.001 for p in pts) and (
                obstacles is None or np.hypot(*(q - obstacles[0, :2])) > 0.0801):
            pts.append(q)
        if len(pts) == n:
            break
    assume(len(pts) == n)
    p = np.array(pts)
    # Nominal inputs aimed at the centre so that constraints bind, plus noise.
    u = -draw(st.floats(0.05, 0.5)) * p + rng.normal(scale=0.1, size=p.shape)
    kwargs = {
        "d_min": d_min,
        "form": draw(st.sampled_from(["linear", "robotarium"])),
        "variant": draw(st.sampled_from(["centralised", "decentralised"])),
        "max_speed": draw(st.sampled_from([None, 0.1, 0.2])),
        "obstacles": obstacles,
        "bounds": (np.array([-side - 0.01, side + 0.01, -side - 0.01, side + 0.01])
                   if with_extras and draw(st.booleans()) else None),
    }
    kwargs["alpha"] = draw(st.sampled_from([0.5, 1.0, 5.0])) if kwargs["form"] == "linear" \
        else 100.0
    return p, u, kwargs


def dense_rows(result, n):
    """A_lin as a dense matrix, rebuilt from the result's rows in the test."""
    rows = result.rows
    a = np.zeros((len(rows), 2 * n))
    for r in range(len(rows)):
        i, j = rows.i[r], rows.j[r]
        a[r, 2 * i:2 * i + 2] -= rows.grad_i[r]
        if j >= 0:
            a[r, 2 * j:2 * j + 2] -= rows.grad_j[r]
    return a


def kkt_residual(result, n):
    """Stationarity residual of u with non-negative multipliers on active constraints (NNLS)."""
    a = dense_rows(result, n)
    x = result.u.reshape(-1)
    slack = result.rhs - a @ x
    cols = [a[r] for r in np.flatnonzero(slack <= 1e-9 * (1 + np.abs(result.rhs)))]
    if result.max_speed is not None:
        for k in range(n):
            norm = np.hypot(*result.u[k])
            if result.max_speed - norm <= 1e-9:
                g = np.zeros(2 * n)
                g[2 * k:2 * k + 2] = result.u[k] / norm
                cols.append(g)
    grad = 2 * (x - result.u_nominal.reshape(-1))
    if not cols:
        return float(np.linalg.norm(grad))
    _, res = nnls(np.array(cols).T, -grad)
    return float(res)


@given(scenes())
def test_filtered_u_satisfies_every_constraint(scene):
    p, u, kw = scene
    r = safety_filter(p, u, **kw)
    assert r.status == "optimal"  # u = 0 is feasible inside the safe set
    a = dense_rows(r, len(p))
    assert np.all(a @ r.u.reshape(-1) <= r.rhs + 1e-9 * (1 + np.abs(r.rhs)))
    if kw["max_speed"] is not None:
        assert np.all(np.linalg.norm(r.u, axis=1) <= kw["max_speed"] * (1 + 1e-9))


@given(scenes())
def test_filtered_u_is_the_qp_optimum_kkt(scene):
    p, u, kw = scene
    r = safety_filter(p, u, **kw)
    assert kkt_residual(r, len(p)) <= 1e-7


@given(scenes(max_robots=14))
def test_pruned_qp_equals_full_qp(scene):
    p, u, kw = scene
    pruned = safety_filter(p, u, prune=True, **kw)
    full = safety_filter(p, u, prune=False, **kw)
    np.testing.assert_allclose(pruned.u, full.u, atol=1e-9)


@settings(max_examples=25)
@given(scenes(max_robots=10))
def test_fast_path_matches_cvxpy_path(scene):
    p, u, kw = scene
    fast = safety_filter(p, u, **kw)
    ref = safety_filter(p, u, solver="cvxpy", **kw)
    assert ref.status in ("optimal", "optimal_inaccurate")
    np.testing.assert_allclose(fast.u, ref.u, atol=1e-6)


def _slsqp(p, u_nom, kw):
    """Independent solve with SciPy's SLSQP, pair rows, obstacles, bounds and the speed bound
    written out by hand from the formulas of §2.6 (no apfcheck.cbf code)."""
    n = len(p)
    if kw["form"] == "robotarium":
        norms = np.linalg.norm(u_nom, axis=1)
        u_nom = np.where(norms[:, None] > 0.2, u_nom * 0.2 / np.maximum(norms, 1e-300)[:, None],
                         u_nom)
    kappa = (lambda h: kw["alpha"] * h) if kw["form"] == "linear" else \
        (lambda h: kw["alpha"] * h ** 3)
    share = 0.5 if kw["variant"] == "decentralised" else 1.0
    rows, rhs = [], []
    for i in range(n):
        for j in range(i + 1, n):
            d = p[i] - p[j]
            h = d @ d - kw["d_min"] ** 2
            if share == 1.0:
                row = np.zeros(2 * n)
                row[2 * i:2 * i + 2], row[2 * j:2 * j + 2] = 2 * d, -2 * d
                rows.append(row)
                rhs.append(kappa(h))
            else:
                for k, g in ((i, 2 * d), (j, -2 * d)):
                    row = np.zeros(2 * n)
                    row[2 * k:2 * k + 2] = g
                    rows.append(row)
                    rhs.append(share * kappa(h))
        if kw["obstacles"] is not None:
            for cx, cy, rs in kw["obstacles"]:
                d = p[i] - np.array([cx, cy])
                row = np.zeros(2 * n)
                row[2 * i:2 * i + 2] = 2 * d
                rows.append(row)
                rhs.append(kappa(d @ d - rs ** 2))
        if kw["bounds"] is not None:
            xmin, xmax, ymin, ymax = kw["bounds"]
            for axis, sign, h in ((0, 1, p[i, 0] - xmin), (0, -1, xmax - p[i, 0]),
                                  (1, 1, p[i, 1] - ymin), (1, -1, ymax - p[i, 1])):
                row = np.zeros(2 * n)
                row[2 * i + axis] = sign
                rows.append(row)
                rhs.append(kappa(h))
    g = np.array(rows).reshape(-1, 2 * n)
    b = np.array(rhs)
    cons = [{"type": "ineq", "fun": lambda x: g @ x + b, "jac": lambda x: g}]
    if kw["max_speed"] is not None:
        s2 = kw["max_speed"] ** 2
        cons.append({"type": "ineq", "fun": lambda x: s2 - (x.reshape(-1, 2) ** 2).sum(1)})
    target = u_nom.reshape(-1)
    res = minimize(lambda x: ((x - target) ** 2).sum(), np.zeros(2 * n),
                   jac=lambda x: 2 * (x - target), constraints=cons, method="SLSQP",
                   options={"ftol": 1e-15, "maxiter": 1000})
    return res


@settings(max_examples=25)
@given(scenes(max_robots=6))
def test_fast_path_matches_an_independent_slsqp_solve(scene):
    p, u, kw = scene
    res = _slsqp(p, u.copy(), kw)
    # SLSQP has no convergence guarantee; a failed run says nothing either way.
    assume(res.success)
    fast = safety_filter(p, u, **kw)
    np.testing.assert_allclose(fast.u, res.x.reshape(-1, 2), atol=1e-6)


@settings(max_examples=10)
@given(st.integers(2, 5), st.integers(0, 2**32 - 1),
       st.sampled_from(["centralised", "decentralised"]), st.sampled_from([0.5, 1.0]))
def test_closed_loop_keeps_h_nonnegative(n, seed, variant, a):
    """Single integrators with alpha * dt <= 1 stay safe (the sampled-data theorem)."""
    rng = np.random.default_rng(seed)
    d_min = 0.11
    pts = []
    while len(pts) < n:
        q = rng.uniform(-0.5, 0.5, 2)
        if all(np.hypot(*(q - p)) > d_min for p in pts):
            pts.append(q)
    start = np.array(pts)
    goals = -start + rng.normal(scale=0.05, size=start.shape)
    dt = 0.5
    r = closed_loop(start, goals, steps=40, dt=dt, d_min=d_min, alpha=a / dt,
                    variant=variant, max_speed=0.2, nominal_limit=0.2)
    assert r.fallbacks == 0
    assert r.barrier.min() >= -1e-12
