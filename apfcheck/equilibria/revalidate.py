"""Independent re-validation of reported critical points in 50-digit mpmath.

Uses only :mod:`apfcheck.potential.reference` (eq. (1)-(2) re-implemented term by term from the
scenario fields, differentiated numerically by mpmath), never the SymPy model, codac or numpy
that produced the point. A point passes when the reference gradient vanishes there to the
accuracy of its enclosure, and (off the switching circles) the reference Hessian has the
signs its type claims. Claims may only use points that passed.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import mpmath

from apfcheck.potential.reference import reference_gradient, reference_hessian

__all__ = ["Revalidation", "revalidate_point", "revalidate_report"]


@dataclass(frozen=True)
class Revalidation:
    """Outcome of the mpmath re-check of one point."""

    ok: bool
    grad_norm: float
    eigenvalues: tuple[float, float] | None
    detail: str


def _eigen(h) -> tuple[float, float]:
    a, b, c = h[0][0], h[0][1], h[1][1]
    mean = (a + c) / 2
    rad = mpmath.sqrt(((a - c) / 2) ** 2 + b * b)
    return float(mean - rad), float(mean + rad)


def revalidate_point(scenario, point: Sequence[float], goal: Sequence[float], kind: str, *,
                     parked: Sequence[Sequence[float]] = (), scale: float = 1.0,
                     check_type: bool = True) -> Revalidation:
    """Re-check that ``point`` is a critical point of type ``kind`` in mpmath.

    ``scale`` is the size of the enclosure's half-width times the local Hessian norm: the
    reference |grad U| must be below ``1e-7 + 10 * scale``.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> revalidate_point(load_scenario("paper"), (0.9, -0.9), (0.9, -0.9), "minimum").ok
    True
    """
    gx, gy = reference_gradient(scenario, point, goal, parked=parked)
    norm = float(mpmath.sqrt(gx * gx + gy * gy))
    tol = 1e-7 + 10 * scale
    ok = math.isfinite(norm) and norm <= tol
    eig = None
    detail = f"|grad U|_mpmath = {norm:.3e} (tolerance {tol:.1e})"
    if check_type and kind in ("minimum", "saddle", "maximum"):
        eig = _eigen(reference_hessian(scenario, point, goal, parked=parked))
        want = {"minimum": eig[0] > 0, "maximum": eig[1] < 0,
                "saddle": eig[0] < 0 < eig[1]}[kind]
        ok = ok and want
        detail += f"; Hessian eigenvalues {eig[0]:.6g}, {eig[1]:.6g} ({kind}: {want})"
    return Revalidation(bool(ok), norm, eig, detail)


def revalidate_report(scenario, report, *, parked: Sequence[Sequence[float]] = ()):
    """A copy of ``report`` with ``revalidated``/``revalidation`` set on every point.

    Rings are checked at three points of the circle; points on a switching circle are checked
    for grad U = 0 only (U is not twice differentiable there, so the type came from the hull
    of both Hessian branches and cannot be re-checked by second differences).
    """
    new = []
    for cp in report.critical_points:
        half = max(cp.enclosure[0][1] - cp.enclosure[0][0],
                   cp.enclosure[1][1] - cp.enclosure[1][0]) / 2
        hnorm = max(abs(v) for v in cp.hessian_eigenvalues) if cp.hessian_eigenvalues else 1.0
        if cp.ring is not None:
            c, r = cp.ring.center, cp.ring.radius
            lo, hi = cp.ring.radius_enclosure
            results = [revalidate_point(scenario, (c[0] + r * math.cos(t), c[1] + r * math.sin(t)),
                                        report.goal, cp.type, parked=parked,
                                        scale=(hi - lo) * max(hnorm, 1.0), check_type=False)
                       for t in (0.0, 2.0943951023931953, 4.1887902047863905)]
            ok = all(v.ok for v in results)
            detail = "ring at 3 angles: " + "; ".join(v.detail for v in results)
        else:
            res = revalidate_point(scenario, cp.point, report.goal, cp.type, parked=parked,
                                   scale=half * max(hnorm, 1.0),
                                   check_type=not cp.on_switching_circle)
            ok, detail = res.ok, res.detail
            inside = all(cp.enclosure[i][0] <= cp.point[i] <= cp.enclosure[i][1]
                         for i in range(2))
            ok = ok and inside
            if not inside:
                detail += "; point outside its enclosure"
        new.append(dataclasses.replace(cp, revalidated=bool(ok), revalidation=detail))
    return dataclasses.replace(report, critical_points=tuple(new))
