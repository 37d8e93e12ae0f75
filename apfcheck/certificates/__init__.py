"""Certificates of critical-point listings that :mod:`apfcheck.checker` re-checks alone.

:func:`critical_points_certificate` turns an :class:`~apfcheck.equilibria.EquilibriumReport`
into a bisection tree over the arena whose every leaf the stand-alone checker can verify
with its own outward-rounded arithmetic: boxes where the gradient excludes 0, boxes around a
pole where U falls along every ray, boxes inside a body, one Krawczyk box per certified
critical point (the engine's enclosure, grown while the checker's test still contracts), and
ring boxes where U is radial and vanishes only on a ring's certified circle.

The tree is paved with the checker's own leaf tests, so a certificate is written only when
every leaf checks; a listing the paving cannot settle within its budget (a saddle the
checker's cruder enclosures cannot isolate) gets no certificate, and the reason says why.
The certificate names the scenario by the SHA-256 of its TOML dump, which is written beside
it: the checker rebuilds U from that file, never from apfcheck.
"""

from __future__ import annotations

import hashlib
import math
from collections import Counter
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any

from apfcheck import checker
from apfcheck.checker import Invalid, Iv

__all__ = ["Certificate", "critical_points_certificate"]

#: Leaves the paving may create before it gives up (a work budget, not a time limit).
MAX_LEAVES = 60_000
#: Bisection depth below which a box that no test settles is left undecided.
MAX_DEPTH = 80


@dataclass(frozen=True)
class Certificate:
    """A certificate document, or the reason there is none.

    Parameters
    ----------
    document
        The JSON document (``schema`` ``apfcheck-certificate/1``); empty when ``reason`` is set.
    scenario_toml
        The scenario dump the document's ``sha256`` names (the checker's second argument).
    leaves
        Leaves by reason.
    reason
        Why there is no certificate; empty when there is one.
    """

    document: dict[str, Any]
    scenario_toml: str
    leaves: dict[str, int] = field(default_factory=dict)
    reason: str = ""

    @property
    def written(self) -> bool:
        """Whether there is a certificate to write."""
        return not self.reason


def _inverse(h) -> list[list[float]] | None:
    a, b, d = h
    det = a * d - b * b
    if det == 0 or not all(map(math.isfinite, (a, b, d, det))):
        return None
    return [[d / det, -b / det], [-b / det, a / det]]


def _text(box) -> list[list[str]]:
    return [[str(lo), str(hi)] for lo, hi in box]


def _grow(u: checker.Potential, enclosure, limit: float = 1.0
          ) -> tuple[list, list, str] | None:
    """The widest square around the engine's enclosure that the checker's Krawczyk accepts,
    with a half-width below ``limit`` (so the squares of two points never overlap)."""
    z = [Fraction((lo + hi) / 2) for lo, hi in enclosure]
    try:
        jet = u.jet(Iv(float(z[0])), Iv(float(z[1])))
    except Invalid:
        return None
    y = _inverse([h.mid() for h in jet.h])
    if y is None:
        return None
    for k in range(40):
        r = Fraction(1, 2 ** (k + 4))
        if r >= limit:
            continue
        box = [(zi - r, zi + r) for zi in z]
        try:
            return box, y, checker.check_krawczyk(u, box, y)
        except Invalid:
            continue
    return None


def _ring(u: checker.Potential, ring) -> dict[str, Any] | None:
    """The widest radius interval around the engine's ring that the checker's 1-D Krawczyk
    test accepts, as the certificate's ring entry."""
    index = next((i for i, (c, _, _) in enumerate(u.repellers)
                  if all(abs(float(a) - b) <= 1e-12 for a, b in zip(c, ring.center, strict=True))),
                 None)
    if index is None:
        return None
    r = Fraction((ring.radius_enclosure[0] + ring.radius_enclosure[1]) / 2)
    for k in range(40):
        half = Fraction(1, 2 ** (k + 6))
        entry = {"repeller": index, "radius": [str(r - half), str(r + half)],
                 "radial_type": ring.radial_type}
        try:
            checker.check_ring(u, entry)
            return entry
        except Invalid:
            continue
    return None


def _near2(box, cx: Fraction, cy: Fraction) -> Fraction:
    """The squared distance from (cx, cy) to the nearest point of the box (exact)."""
    dx = max(box[0][0] - cx, 0, cx - box[0][1])
    dy = max(box[1][0] - cy, 0, cy - box[1][1])
    return dx * dx + dy * dy


def _spacing(cp, points) -> float:
    """Half the Chebyshev distance from ``cp`` to the nearest other point."""
    gaps = [max(abs(cp.point[0] - o.point[0]), abs(cp.point[1] - o.point[1]))
            for o in points if o is not cp]
    return min(gaps, default=2.0) / 2


class _Paving:
    def __init__(self, u: checker.Potential, seeds: list, rings: list[dict[str, Any]] = ()):
        self.u, self.seeds, self.rings = u, seeds, list(rings)
        self.points: list[dict[str, Any]] = []
        self.leaves: Counter[str] = Counter()

    def leaf(self, reason: str, box, **extra) -> dict[str, Any]:
        self.leaves[reason] += 1
        return {"leaf": reason, "box": _text(box), **extra}

    def split(self, box, axis: int, at: Fraction, depth: int, seeds) -> dict[str, Any]:
        lo, hi = list(box), list(box)
        lo[axis], hi[axis] = (box[axis][0], at), (at, box[axis][1])
        return {"split": axis, "at": str(at), "lo": self.node(lo, depth + 1, seeds),
                "hi": self.node(hi, depth + 1, seeds)}

    def node(self, box, depth: int, seeds) -> dict[str, Any]:
        inside = [s for s in seeds
                  if all(b[0] <= lo and hi <= b[1] for b, (lo, hi) in zip(box, s[0], strict=True))]
        if inside:
            return self.carve(box, depth, inside)
        settled = self.settle(box)
        if settled is not None:
            return settled
        if depth >= MAX_DEPTH or sum(self.leaves.values()) >= MAX_LEAVES:
            return self.leaf("undecided", box)
        axis = 0 if box[0][1] - box[0][0] >= box[1][1] - box[1][0] else 1
        return self.split(box, axis, (box[axis][0] + box[axis][1]) / 2, depth, ())

    def carve(self, box, depth: int, inside) -> dict[str, Any]:
        # Several seeds: first a cut that separates them and crosses none (an edge of one).
        for axis in (0, 1):
            for cut in sorted({edge for s in inside for edge in s[0][axis]}):
                if box[axis][0] < cut < box[axis][1] \
                        and not any(s[0][axis][0] < cut < s[0][axis][1] for s in inside) \
                        and any(s[0][axis][1] <= cut for s in inside) \
                        and any(s[0][axis][0] >= cut for s in inside) and len(inside) > 1:
                    return self.split(box, axis, cut, depth, inside)
        # One seed: cut along its edges until the box is its Krawczyk box.
        seed_box, y, kind = inside[0]
        for axis in (0, 1):
            for cut in seed_box[axis]:
                if box[axis][0] < cut < box[axis][1]:
                    return self.split(box, axis, cut, depth, inside)
        self.points.append({"type": kind, "preconditioner": y, "box": _text(box)})
        return self.leaf("krawczyk", box, point=len(self.points) - 1)

    def near(self, box) -> list[int]:
        """Repellers whose influence disc (centre distance <= offset + rho0) meets the box:
        only those can make a pole or a body leaf."""
        out = []
        for i, ((cx, cy), rho0, offset) in enumerate(self.u.repellers):
            if _near2(box, cx, cy) <= (offset + rho0) ** 2:
                out.append(i)
        return out

    def touches(self, box, ring) -> bool:
        """Whether the box's distance range from the ring's centre meets its radius interval
        (only such a box can be a ring leaf that no other test settles)."""
        (cx, cy), _, _ = self.u.repellers[ring["repeller"]]
        lo, hi = (Fraction(v) for v in ring["radius"])
        far = max((px - cx) ** 2 + (py - cy) ** 2 for px in box[0] for py in box[1])
        return _near2(box, cx, cy) <= hi * hi and far >= lo * lo

    def settle(self, box) -> dict[str, Any] | None:
        try:
            checker.check_excluded(self.u, box)
            return self.leaf("excluded", box)
        except Invalid:
            pass
        for k, ring in enumerate(self.rings):
            if self.touches(box, ring):
                try:
                    checker.check_ring_leaf(self.u, box, ring)
                    return self.leaf("ring", box, ring=k)
                except Invalid:
                    pass
        for i in self.near(box):
            for reason, test in (("body", checker.check_body), ("pole", checker.check_pole)):
                try:
                    test(self.u, box, i)
                    return self.leaf(reason, box, repeller=i)
                except Invalid:
                    pass
        return None


def critical_points_certificate(scenario, goal: str | tuple[float, float], report,
                                scenario_toml: str | None = None) -> Certificate:
    """The certificate of ``report``'s listing, or the reason there is none.

    Parameters
    ----------
    scenario
        The validated scenario the report speaks of.
    goal
        ``"dock"``, ``"fire:K"`` or ``(x, y)``: how the certificate names the goal.
    report
        :func:`~apfcheck.equilibria.find_critical_points`'s result for that goal.
    scenario_toml
        The scenario's TOML text (default: :func:`~apfcheck.scenario.dumps_scenario`).

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> from apfcheck.equilibria import find_critical_points, resolve_goal
    >>> s = load_scenario("paper")
    >>> report = find_critical_points(s, resolve_goal(s, "dock"), revalidate=False)
    >>> cert = critical_points_certificate(s, "dock", report)
    >>> checker.check(cert.document, cert.scenario_toml.encode())[:40]
    'valid: 3 critical points (1 minimum, 2 s'
    """
    import tomllib

    from apfcheck.scenario import dumps_scenario

    text = dumps_scenario(scenario) if scenario_toml is None else scenario_toml
    if not report.complete:
        return Certificate({}, text, reason="the listing is not complete: nothing to certify")
    doc = tomllib.loads(text, parse_float=Fraction)
    name = list(goal) if isinstance(goal, tuple) else goal
    cert_goal = [repr(float(g)) for g in name] if isinstance(name, list) else name
    try:
        u = checker.Potential(doc, checker.goal_point(doc, cert_goal))
    except Invalid as exc:
        return Certificate({}, text, reason=f"the checker cannot rebuild U: {exc}")
    isolated = [cp for cp in report.critical_points if cp.ring is None]
    seeds = [_grow(u, cp.enclosure, _spacing(cp, isolated)) for cp in isolated]
    if None in seeds:
        return Certificate({}, text, reason="the checker's Krawczyk test does not isolate "
                                            "every certified point")
    rings = [_ring(u, cp.ring) for cp in report.critical_points if cp.ring is not None]
    if None in rings:
        return Certificate({}, text, reason="the checker's 1-D Krawczyk test does not isolate "
                                            "the radius of every ring")
    xmin, xmax, ymin, ymax = (checker.number(b) for b in doc["arena"]["bounds"])
    paving = _Paving(u, seeds, rings)
    tree = paving.node([(xmin, xmax), (ymin, ymax)], 0, seeds)
    leaves = dict(sorted(paving.leaves.items()))
    if leaves.get("undecided"):
        return Certificate({}, text, leaves, reason=f"{leaves['undecided']} boxes stayed "
                                                    "undecided by the checker's tests")
    document = {"schema": checker.SCHEMA, "kind": "critical-points",
                "scenario": {"name": scenario.name,
                             "sha256": hashlib.sha256(text.encode("utf-8")).hexdigest()},
                "goal": cert_goal, "points": paving.points, "rings": rings, "tree": tree}
    return Certificate(document, text, leaves)
