"""Symbolic facts behind the CBF claims: continuous-time invariance and the sampled-data
condition on ``alpha * dt``.

This module owns SymPy derivations only (no solver, no simulation).  Each function returns a
frozen record whose fields are SymPy expressions or booleans that the derivation *checked*
(by ``simplify`` to zero or by SymPy's assumption system), so a claim can turn them into a
verdict and a report can print them.

Sampled data.  For single integrators with step ``dt`` and a constant input over the step,
``d = p_i - p_j`` becomes ``d + dt w`` with ``w = u_i - u_j``, so

    h_{k+1} = h + dt s + dt^2 ||w||^2,      s = 2 d^T w,   ||w||^2 >= s^2 / (4 ||d||^2)

(Cauchy-Schwarz, with equality for ``w`` parallel to ``d``).  The CBF row demands
``s >= -kappa(h)``.  Minimising the lower bound over admissible ``s`` gives the exact
worst case over every input the constraint admits.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

__all__ = ["ContinuousInvariance", "SampledCondition", "continuous_invariance",
           "feasibility_at_zero", "sampled_condition"]


@dataclass(frozen=True)
class ContinuousInvariance:
    """Checked identities of the continuous-time argument.

    Parameters
    ----------
    chain_rule
        ``d/dt h(p_i(t), p_j(t)) - grad h^T (dp_i/dt, dp_j/dt)`` simplified (must be 0).
    comparison_linear
        ``d/dt (h e^{alpha t}) - e^{alpha t} (h' + alpha h)`` simplified (must be 0): with
        ``h' + alpha h >= 0`` the product is non-decreasing, so ``h(t) >= h(0) e^{-alpha t}``.
    cubic_solution
        Residual of ``y = y0 / sqrt(1 + 2 gamma y0^2 t)`` in ``y' = -gamma y^3`` (must be 0);
        the comparison solution of the Robotarium form stays positive.
    cubic_positive
        SymPy's assumption system confirms that solution is positive for ``y0, gamma, t > 0``.
    """

    chain_rule: sp.Expr
    comparison_linear: sp.Expr
    cubic_solution: sp.Expr
    cubic_positive: bool

    @property
    def holds(self) -> bool:
        """Whether every identity reduced to zero and the positivity was confirmed."""
        return (self.chain_rule == 0 and self.comparison_linear == 0
                and self.cubic_solution == 0 and self.cubic_positive)


def continuous_invariance() -> ContinuousInvariance:
    """Derive the continuous-time forward invariance of ``h_ij = ||p_i - p_j||^2 - d_min^2``.

    Examples
    --------
    >>> continuous_invariance().holds
    True
    """
    t = sp.symbols("t", real=True)
    d_min, alpha, gamma, y0 = sp.symbols("d_min alpha gamma y0", positive=True)
    xi, yi, xj, yj = (sp.Function(n, real=True)(t) for n in ("x_i", "y_i", "x_j", "y_j"))
    h = (xi - xj) ** 2 + (yi - yj) ** 2 - d_min ** 2
    q = sp.symbols("qx_i qy_i qx_j qy_j", real=True)
    h_sym = (q[0] - q[2]) ** 2 + (q[1] - q[3]) ** 2 - d_min ** 2
    grad = [sp.diff(h_sym, v) for v in q]
    subs = dict(zip(q, (xi, yi, xj, yj), strict=True))
    velocity = [sp.diff(v, t) for v in (xi, yi, xj, yj)]
    chain = sp.simplify(sp.diff(h, t) - sum(g.subs(subs) * v for g, v in
                                            zip(grad, velocity, strict=True)))
    hf = sp.Function("h", real=True)(t)
    comparison = sp.simplify(sp.diff(hf * sp.exp(alpha * t), t)
                             - sp.exp(alpha * t) * (sp.diff(hf, t) + alpha * hf))
    tp = sp.symbols("tau", positive=True)
    y = y0 / sp.sqrt(1 + 2 * gamma * y0 ** 2 * tp)
    cubic = sp.simplify(sp.diff(y, tp) + gamma * y ** 3)
    return ContinuousInvariance(chain, comparison, cubic, bool(y.is_positive))


@dataclass(frozen=True)
class SampledCondition:
    """The exact one-step condition for Euler-sampled single integrators, linear form.

    Parameters
    ----------
    worst_case
        ``min h_{k+1}`` over every admissible input, as a function of ``h``, ``d_min`` and
        ``a = alpha dt`` in the branch ``a h < 2 ||d||^2`` (the vertex of the bound is not
        admissible): ``h (1 - a + a^2 h / (4 (h + d_min^2)))``.
    vertex_branch
        ``h_{k+1}`` when the unconstrained minimiser ``s = -2 ||d||^2 / dt`` is admissible
        (only possible for ``a > 2``): ``-d_min^2 < 0``.
    threshold
        ``t* = 4 (a - 1) / a^2``: for ``a > 1`` every state with ``h / ||d||^2 < t*`` admits an
        input that makes ``h_{k+1} < 0``.
    safe_for_a_le_1
        Checked: for ``0 < a <= 1`` the worst case is non-negative for every ``h >= 0``, and
        the vertex branch is not admissible.
    unsafe_for_a_gt_1
        Checked: for ``a > 1`` the threshold is positive, so violating states exist.
    """

    worst_case: sp.Expr
    vertex_branch: sp.Expr
    threshold: sp.Expr
    safe_for_a_le_1: bool
    unsafe_for_a_gt_1: bool

    @property
    def condition(self) -> str:
        """The condition in words."""
        return "alpha * dt <= 1"


def sampled_condition() -> SampledCondition:
    """Derive, symbolically, when ``h_{k+1} >= 0`` for all inputs the linear CBF row admits.

    Examples
    --------
    >>> c = sampled_condition()
    >>> c.safe_for_a_le_1, c.unsafe_for_a_gt_1, c.threshold
    (True, True, 4*(a - 1)/a**2)
    """
    h, d_min, dt, a = sp.symbols("h d_min dt a", positive=True)
    s = sp.symbols("s", real=True)
    r2 = h + d_min ** 2  # ||d||^2
    bound = h + dt * s + dt ** 2 * s ** 2 / (4 * r2)
    vertex = sp.solve(sp.diff(bound, s), s)[0]  # -2 r2 / dt
    vertex_value = sp.simplify(bound.subs(s, vertex))
    alpha = a / dt
    at_constraint = sp.factor(sp.simplify(bound.subs(s, -alpha * h)))
    ratio = sp.simplify(at_constraint / h)  # 1 - a + a^2 t / 4 with t = h / r2
    tau = sp.symbols("t", positive=True)
    ratio_t = sp.simplify(ratio.subs(h, tau * d_min ** 2 / (1 - tau)))
    threshold = sp.simplify(sp.solve(sp.Eq(ratio_t, 0), tau)[0])
    # a <= 1: write a = 1 - e with 0 <= e < 1; the ratio is (e + a^2 t / 4) >= 0.
    e = sp.symbols("e", nonnegative=True)
    safe = bool(sp.simplify(ratio_t.subs(a, 1 - e) - (e + (1 - e) ** 2 * tau / 4)) == 0
                and (e + (1 - e) ** 2 * tau / 4).is_nonnegative)
    # ... and the vertex branch needs a h >= 2 ||d||^2, impossible for a <= 2 (a = 2 - e).
    vertex_gap = sp.expand((a * h - 2 * r2).subs(a, 2 - e))  # = -e h - 2 d_min^2
    safe = safe and bool(vertex_gap.is_negative)
    # a > 1: a = 1 + e with e > 0 gives a positive threshold.
    ep = sp.symbols("epsilon", positive=True)
    unsafe = bool(sp.simplify(threshold.subs(a, 1 + ep)).is_positive)
    return SampledCondition(at_constraint, vertex_value, threshold, safe, unsafe)


def feasibility_at_zero() -> dict[str, bool]:
    """Check that ``u = 0`` satisfies every row and cone of the filter wherever ``h >= 0``.

    Each row is ``grad h^T u + kappa(h) >= 0``; at ``u = 0`` it reads ``kappa(h) >= 0``, true
    for ``kappa(h) = alpha h`` and ``gamma h^3`` with ``alpha, gamma > 0``, ``h >= 0``; the
    cone ``||u_i|| <= max_speed`` holds at 0.  Returns each check by name (all must be True).

    Examples
    --------
    >>> all(feasibility_at_zero().values())
    True
    """
    h = sp.symbols("h", nonnegative=True)
    alpha, gamma, max_speed = sp.symbols("alpha gamma max_speed", positive=True)
    gx, gy, ux, uy = sp.symbols("g_x g_y u_x u_y", real=True)
    zero = {ux: 0, uy: 0}
    row_linear = (gx * ux + gy * uy + alpha * h).subs(zero)
    row_cubic = (gx * ux + gy * uy + gamma * h ** 3).subs(zero)
    cone = (max_speed - sp.sqrt(ux ** 2 + uy ** 2)).subs(zero)
    return {
        "linear row at u=0 is alpha*h >= 0": bool(row_linear.is_nonnegative),
        "robotarium row at u=0 is gamma*h**3 >= 0": bool(row_cubic.is_nonnegative),
        "speed cone at u=0 is max_speed >= 0": bool(cone.is_nonnegative),
        "decentralised half row at u=0 is alpha*h/2 >= 0":
            bool((row_linear / 2).is_nonnegative),
    }
