#!/usr/bin/env python3
"""An independent checker of apfcheck's critical-point certificates, standard library only.

Run it as ``python checker.py CERTIFICATE.json SCENARIO.toml``. It imports nothing of apfcheck,
numpy, SymPy or codac: it rebuilds the potential U of one robot from the scenario file by its
own code, and re-checks every leaf of the certificate's bisection tree with interval arithmetic
rounded outward after every operation. It prints ``valid`` and exits 0, or prints the first leaf
that fails, with the reason, and exits 1 (2 for a file it cannot read).

Soundness, in short (docs/certificates.md has the whole argument):

* Every number of the scenario and the certificate is read as the exact decimal it shows
  (``Fraction``) and enclosed by the two doubles around it.
* ``+ - * /`` and ``sqrt`` are correctly rounded in IEEE 754, so moving each computed bound one
  ulp outward (``math.nextafter``) encloses the exact result. ``exp`` is not correctly rounded
  in every libm; its bounds move four ulps outward.
* A jet carries enclosures of U, its gradient and its Hessian over a box (forward-mode
  differentiation: every rule is applied to intervals). Where U switches formula inside a box
  (``rho = rho0`` for Khatib's term, ``d = d*`` for the quadratic-conic attraction), the jet is
  the hull of both pieces. Those switches are C^1, so the hull encloses the gradient and
  Clarke's generalised Hessian, which is what Krawczyk's mean-value form needs.

A leaf is

``excluded``
    one component of the gradient enclosure over the box excludes 0: no critical point;
``krawczyk``
    ``K = m - Y g(m) + (I - Y H(X)) (X - m)`` lies in the interior of the box X, with m its
    midpoint and Y the certificate's preconditioner: exactly one critical point, whose type the
    interval Hessian decides (``minimum``, ``maximum``, ``saddle``) or leaves ``degenerate``;
``pole``
    the box meets a repeller's pole set (its centre, or its body in surface mode) and the
    radial derivative ``(q - c) . grad U`` is negative on the rest of the box, so U has no
    critical point there;
``body``
    the box lies inside a repeller's body (surface mode), off the free space;
``ring``
    U is radial about the centre of a repeller that is also the goal over the box, and its
    radial derivative has no root in the box's distance range outside a ring's certified
    radius interval: the critical points in the box are that circle's.

The tree's nodes split a box in two at a point strictly inside it, so the leaves cover the
domain (the arena); each leaf also names its box, which must be the one the splits give.
Every check recomputes what it needs; the certificate's numbers are only where to look.
"""

from __future__ import annotations

import hashlib
import json
import math
import sys
import tomllib
from fractions import Fraction

SCHEMA = "apfcheck-certificate/1"
_EXP_ULPS = 4


class Invalid(Exception):
    """A certificate that does not check, with the reason."""


# Intervals -------------------------------------------------------------------------------------

def _down(x: float, ulps: int = 1) -> float:
    for _ in range(ulps):
        x = math.nextafter(x, -math.inf)
    return x


def _up(x: float, ulps: int = 1) -> float:
    for _ in range(ulps):
        x = math.nextafter(x, math.inf)
    return x


class Iv:
    """A closed interval ``[lo, hi]`` of doubles; every operation rounds outward.

    >>> x = Iv(1.0) / Iv(3.0)
    >>> x.lo < 1/3 < x.hi or x.lo <= Fraction(1, 3) <= x.hi
    True
    """

    __slots__ = ("hi", "lo")

    def __init__(self, lo: float, hi: float | None = None):
        hi = lo if hi is None else hi
        if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
            raise Invalid(f"not a finite interval: [{lo!r}, {hi!r}]")
        self.lo, self.hi = float(lo), float(hi)

    @staticmethod
    def exact(value: Fraction | int) -> Iv:
        """The tightest interval of doubles around an exact rational."""
        f = float(value)
        return Iv(f if Fraction(f) <= value else _down(f), f if Fraction(f) >= value else _up(f))

    def __repr__(self) -> str:
        return f"Iv({self.lo!r}, {self.hi!r})"

    def __add__(self, o: Iv) -> Iv:
        return Iv(_down(self.lo + o.lo), _up(self.hi + o.hi))

    def __sub__(self, o: Iv) -> Iv:
        return Iv(_down(self.lo - o.hi), _up(self.hi - o.lo))

    def __neg__(self) -> Iv:
        return Iv(-self.hi, -self.lo)

    def __mul__(self, o: Iv) -> Iv:
        p = (self.lo * o.lo, self.lo * o.hi, self.hi * o.lo, self.hi * o.hi)
        return Iv(_down(min(p)), _up(max(p)))

    def __truediv__(self, o: Iv) -> Iv:
        if o.lo <= 0.0 <= o.hi:
            raise Invalid("division by an interval that contains 0")
        q = (self.lo / o.lo, self.lo / o.hi, self.hi / o.lo, self.hi / o.hi)
        return Iv(_down(min(q)), _up(max(q)))

    def sqr(self) -> Iv:
        a, b = abs(self.lo), abs(self.hi)
        lo = 0.0 if self.lo <= 0.0 <= self.hi else _down(min(a, b) ** 2)
        return Iv(max(lo, 0.0), _up(max(a, b) ** 2))

    def sqrt(self) -> Iv:
        lo = max(self.lo, 0.0)
        return Iv(max(_down(math.sqrt(lo)), 0.0), _up(math.sqrt(max(self.hi, 0.0))))

    def exp(self) -> Iv:
        return Iv(max(_down(math.exp(self.lo), _EXP_ULPS), 0.0), _up(math.exp(self.hi), _EXP_ULPS))

    def hull(self, o: Iv) -> Iv:
        return Iv(min(self.lo, o.lo), max(self.hi, o.hi))

    def meet_nonneg(self) -> Iv:
        """The part at or above 0 (the interval itself when it lies above)."""
        if self.hi < 0.0:
            raise Invalid("no non-negative part")
        return Iv(max(self.lo, 0.0), self.hi)

    def mid(self) -> float:
        return self.lo + (self.hi - self.lo) / 2

    def excludes_zero(self) -> bool:
        return self.lo > 0.0 or self.hi < 0.0


ZERO, ONE = Iv(0.0), Iv(1.0)


# Jets: value, gradient and Hessian in (x, y), each an interval -------------------------------

class Jet:
    """Enclosures of f, (f_x, f_y) and (f_xx, f_xy, f_yy) over one box.

    ``h`` is None in a first-order jet (what an exclusion needs): every operation then skips
    the Hessian, which is most of the work.
    """

    __slots__ = ("d", "h", "v")

    def __init__(self, v: Iv, d: tuple[Iv, Iv] = (ZERO, ZERO),
                 h: tuple[Iv, Iv, Iv] | None = (ZERO,) * 3):
        self.v, self.d, self.h = v, d, h

    @staticmethod
    def variables(x: Iv, y: Iv, *, hessian: bool = True) -> tuple[Jet, Jet]:
        h = (ZERO,) * 3 if hessian else None
        return Jet(x, (ONE, ZERO), h), Jet(y, (ZERO, ONE), h)

    def __add__(self, o: Jet) -> Jet:
        return Jet(self.v + o.v, _pairwise(self.d, o.d, Iv.__add__),
                   _pairwise(self.h, o.h, Iv.__add__))

    def __sub__(self, o: Jet) -> Jet:
        return Jet(self.v - o.v, _pairwise(self.d, o.d, Iv.__sub__),
                   _pairwise(self.h, o.h, Iv.__sub__))

    def scale(self, c: Iv) -> Jet:
        return Jet(self.v * c, tuple(c * a for a in self.d),
                   None if self.h is None else tuple(c * a for a in self.h))

    def __mul__(self, o: Jet) -> Jet:
        (ux, uy), (wx, wy) = self.d, o.d
        u, w = self.v, o.v
        d = (ux * w + u * wx, uy * w + u * wy)
        if self.h is None or o.h is None:
            return Jet(u * w, d, None)
        (uxx, uxy, uyy), (wxx, wxy, wyy) = self.h, o.h
        return Jet(u * w, d, (uxx * w + ux * wx + ux * wx + u * wxx,
                              uxy * w + ux * wy + uy * wx + u * wxy,
                              uyy * w + uy * wy + uy * wy + u * wyy))

    def chain(self, f0: Iv, f1: Iv, f2) -> Jet:
        """``f(self)`` given enclosures of f and f' over the range of ``self.v``, and
        ``f2()`` giving f'' (called only for a second-order jet)."""
        (ux, uy) = self.d
        d = (f1 * ux, f1 * uy)
        if self.h is None:
            return Jet(f0, d, None)
        (uxx, uxy, uyy), c = self.h, f2()
        return Jet(f0, d, (c * ux * ux + f1 * uxx, c * ux * uy + f1 * uxy,
                           c * uy * uy + f1 * uyy))

    def sqrt(self) -> Jet:
        s = self.v.sqrt()
        return self.chain(s, ONE / (Iv(2.0) * s), lambda: -ONE / (Iv(4.0) * s * self.v))

    def recip(self) -> Jet:
        r = ONE / self.v
        return self.chain(r, -r.sqr(), lambda: Iv(2.0) * r.sqr() * r)

    def exp(self) -> Jet:
        e = self.v.exp()
        return self.chain(e, e, lambda: e)

    def sqr(self) -> Jet:
        # The value by Iv.sqr: x*x over [-1, 1] would lose that a square is never negative.
        return self.chain(self.v.sqr(), Iv(2.0) * self.v, lambda: Iv(2.0))

    def power(self, n: int) -> Jet:
        if n == 0:
            return Jet(ONE)
        out = self
        for _ in range(n - 1):
            out = out * self
        return out

    def hull(self, o: Jet) -> Jet:
        return Jet(self.v.hull(o.v), _pairwise(self.d, o.d, Iv.hull),
                   _pairwise(self.h, o.h, Iv.hull))


def _pairwise(a, b, op):
    if a is None or b is None:
        return None
    return tuple(op(p, q) for p, q in zip(a, b, strict=True))


def _const(c: Iv) -> Jet:
    return Jet(c)


# The potential, rebuilt from the scenario file ---------------------------------------------------

class Potential:
    """U of one robot heading for ``goal``: attraction plus one term per static repeller.

    Repellers are every tree, and every fire once per ``fire_rho0`` entry when fires repel.
    The scenario's numbers are exact (``Fraction``); ``surface`` distance subtracts the tree's
    and the robot's radii from the centre distance (fires have no body).
    """

    def __init__(self, scenario: dict, goal: tuple[Fraction, Fraction]):
        pot = scenario.get("potential", {})
        self.attractive = pot.get("attractive", "quadratic")
        self.repulsive = pot.get("repulsive", "khatib")
        if self.attractive not in ("quadratic", "conic", "quadratic-conic"):
            raise Invalid(f"attractive = {self.attractive!r} is not a family this checker knows")
        if self.repulsive not in ("khatib", "ge-cui", "exponential"):
            raise Invalid(f"repulsive = {self.repulsive!r} is not a family this checker knows")
        num = number
        self.k_att, self.k_rep = num(pot.get("k_att", 1)), num(pot.get("k_rep", 0))
        self.switch = num(pot["switch_distance"]) if "switch_distance" in pot else None
        self.n = int(pot.get("n", 2))
        self.gain = num(pot.get("gain", 0))
        self.length = num(pot.get("length", 1))
        self.goal = goal
        rho0 = num(pot.get("rho0", 0))
        surface = pot.get("distance", "center") == "surface"
        r_robot = num(scenario.get("robots", {}).get("radius", 0))
        self.repellers = [((num(t["center"][0]), num(t["center"][1])), rho0,
                           num(t["radius"]) + r_robot if surface else Fraction(0))
                          for t in scenario.get("trees", [])]
        if pot.get("fires_repel", False):
            self.repellers += [((num(f["center"][0]), num(f["center"][1])), num(r0), Fraction(0))
                               for r0 in pot.get("fire_rho0", [])
                               for f in scenario.get("fires", [])]

    def jet(self, x: Iv, y: Iv, *, skip: list[int] = (), hessian: bool = True) -> Jet:
        """U over the box ``x`` by ``y`` (without the repellers in ``skip``)."""
        jx, jy = Jet.variables(x, y, hessian=hessian)
        gx, gy = (_const(Iv.exact(g)) for g in self.goal)
        d2 = (jx - gx).sqr() + (jy - gy).sqr()
        out = self._attraction(d2)
        for i, (center, rho0, offset) in enumerate(self.repellers):
            if i not in skip:
                out = out + self._repulsion(self.rho(jx, jy, center, offset), rho0, d2)
        return out

    @staticmethod
    def rho(jx: Jet, jy: Jet, center, offset: Fraction) -> Jet:
        cx, cy = (_const(Iv.exact(c)) for c in center)
        r = ((jx - cx).sqr() + (jy - cy).sqr()).sqrt()
        return r - _const(Iv.exact(offset)) if offset else r

    def _attraction(self, d2: Jet) -> Jet:
        k = Iv.exact(self.k_att)
        half = d2.scale(k / Iv(2.0))
        if self.attractive == "quadratic":
            return half
        d = d2.sqrt()
        if self.attractive == "conic":
            return d.scale(k)
        s = Iv.exact(self.switch)
        outer = d.scale(k * s) - _const(k * s.sqr() / Iv(2.0))
        return _piecewise(d.v, s, half, outer)

    def _repulsion(self, rho: Jet, rho0: Fraction, d2: Jet) -> Jet:
        if self.repulsive == "exponential":
            return rho.scale(-ONE / Iv.exact(self.length)).exp().scale(Iv.exact(self.gain))
        r0 = Iv.exact(rho0)
        if rho.v.lo > r0.hi:
            return Jet(ZERO)
        inner = (rho.recip() - _const(ONE / r0)).sqr().scale(Iv.exact(self.k_rep) / Iv(2.0))
        if self.repulsive == "ge-cui":
            inner = inner * _even_power(d2, self.n)
        return _piecewise(rho.v, r0, inner, Jet(ZERO))


def _even_power(d2: Jet, n: int) -> Jet:
    return d2.power(n // 2) if n % 2 == 0 else d2.sqrt().power(n)


def _piecewise(t: Iv, at: Iv, below: Jet, above: Jet) -> Jet:
    """``below`` where ``t <= at``, ``above`` beyond; the hull where the box straddles."""
    if t.hi <= at.lo:
        return below
    if t.lo > at.hi:
        return above
    return below.hull(above)


def number(value) -> Fraction:
    if isinstance(value, bool) or not isinstance(value, (int, Fraction)):
        raise Invalid(f"not a number: {value!r}")
    return Fraction(value)


def _decimal(value) -> Fraction:
    """A certificate's number: a decimal string, an int or a float (its exact binary value)."""
    if isinstance(value, str):
        return Fraction(value)
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise Invalid(f"not a number: {value!r}")
    return Fraction(value)


# The leaves ------------------------------------------------------------------------------------

def _box_interval(lo: Fraction, hi: Fraction) -> Iv:
    return Iv(Iv.exact(lo).lo, Iv.exact(hi).hi)


def check_excluded(u: Potential, box) -> None:
    """No critical point: a gradient component excludes 0 over the box."""
    grad = u.jet(*(_box_interval(*b) for b in box), hessian=False).d
    if not any(g.excludes_zero() for g in grad):
        raise Invalid(f"the gradient enclosure {grad} contains 0")


def check_krawczyk(u: Potential, box, preconditioner) -> str:
    """Exactly one critical point in the box; returns its type from the interval Hessian."""
    if not (isinstance(preconditioner, list) and len(preconditioner) == 2 and all(
            isinstance(row, list) and len(row) == 2 for row in preconditioner)):
        raise Invalid(f"the preconditioner {preconditioner!r} is not a 2 x 2 matrix")
    x = [_box_interval(*b) for b in box]
    m = [xi.mid() for xi in x]
    g = u.jet(Iv(m[0]), Iv(m[1]), hessian=False).d
    hxx, hxy, hyy = u.jet(*x).h
    h = ((hxx, hxy), (hxy, hyy))
    y = [[Iv(float(_decimal(v))) for v in row] for row in preconditioner]
    for i in range(2):
        k = Iv(m[i]) - (y[i][0] * g[0] + y[i][1] * g[1])
        for j in range(2):
            yh = y[i][0] * h[0][j] + y[i][1] * h[1][j]
            k = k + ((ONE if i == j else ZERO) - yh) * (x[j] - Iv(m[j]))
        lo, hi = box[i]
        if not (Fraction(k.lo) > lo and Fraction(k.hi) < hi):
            raise Invalid(f"the Krawczyk image {k} is not inside ({lo}, {hi}) on axis {i}")
    det = hxx * hyy - hxy.sqr()
    if det.lo > 0.0:
        return "minimum" if hxx.lo > 0.0 else "maximum" if hxx.hi < 0.0 else "degenerate"
    return "saddle" if det.hi < 0.0 else "degenerate"


def check_pole(u: Potential, box, index: int) -> None:
    """No critical point in the box off the pole set of repeller ``index``.

    The terms at that centre c with that body offset share the pole (a fire repels once per
    ``fire_rho0``). With r = |q - c|, rho = r - offset and P = (q - c) . grad of the other
    terms, ``(q - c) . grad U`` has the sign of ``(rho^3 / r) (q - c) . grad U`` for rho > 0.
    Khatib's term contributes ``r term'(rho)`` to the dot product, and
    ``rho^3 term'(rho) = -k_rep (1 - rho/rho0)``, so the test is that
    ``rho^2 [0, 1] P - sum k_rep (1 - rho/rho0)`` is negative (``rho / r`` lies in [0, 1]):
    U falls strictly along every ray out of the pole. A Ge-Cui term ``khatib * d^n`` gives
    ``-k_rep (1 - rho/rho0) d^n + (rho / r) k_rep/2 (1 - rho/rho0)^2 (q - c) . grad d^n``.
    """
    if u.repulsive not in ("khatib", "ge-cui"):
        raise Invalid(f"a {u.repulsive} repulsion has no pole")
    if not (isinstance(index, int) and 0 <= index < len(u.repellers)):
        raise Invalid(f"no repeller {index!r}")
    center, _, offset = u.repellers[index]
    shared = [j for j, (c, _, s) in enumerate(u.repellers) if c == center and s == offset]
    x = [_box_interval(*b) for b in box]
    rest = u.jet(*x, skip=shared, hessian=False)
    qc = [xi - Iv.exact(c) for xi, c in zip(x, center, strict=True)]
    rho = ((qc[0].sqr() + qc[1].sqr()).sqrt() - Iv.exact(offset)).meet_nonneg()
    e = rho.sqr() * Iv(0.0, 1.0) * (qc[0] * rest.d[0] + qc[1] * rest.d[1])
    k = Iv.exact(u.k_rep)
    if u.repulsive == "ge-cui":
        gx, gy = (Iv.exact(g) for g in u.goal)
        d2 = (x[0] - gx).sqr() + (x[1] - gy).sqr()
        dn = _even_power(Jet(d2, (Iv(2.0) * (x[0] - gx), Iv(2.0) * (x[1] - gy)), None), u.n)
        pull = qc[0] * dn.d[0] + qc[1] * dn.d[1]
    for j in shared:
        r0 = Iv.exact(u.repellers[j][1])
        if rho.hi >= r0.lo:
            raise Invalid(f"the box reaches rho = {rho.hi}, not inside rho0 = {r0.lo}")
        falling = ONE - rho / r0
        if u.repulsive == "khatib":
            e = e - k * falling
        else:
            e = e - k * falling * dn.v + Iv(0.0, 1.0) * k / Iv(2.0) * falling.sqr() * pull
    if not e.hi < 0.0:
        raise Invalid(f"the radial derivative is not negative: rho^3/r (q-c).grad U in {e}")


def check_body(u: Potential, box, index: int) -> None:
    """The box lies inside repeller ``index``'s body: no point of the free space."""
    if not (isinstance(index, int) and 0 <= index < len(u.repellers)):
        raise Invalid(f"no repeller {index!r}")
    (cx, cy), _, offset = u.repellers[index]
    far = max((px - cx) ** 2 + (py - cy) ** 2 for px in box[0] for py in box[1])
    if far > offset ** 2:
        raise Invalid(f"a corner is outside the body of repeller {index}")


def radial(u: Potential, index: int, r: Iv) -> Jet:
    """``f(r)``, U along a ray out of repeller ``index``'s centre, as a jet in r (first
    derivative ``d[0]``, second ``h[0]``): the attraction and every term at that centre, for a
    goal at the centre (elsewhere the other terms are checked to vanish)."""
    center = u.repellers[index][0]
    jr = Jet(r, (ONE, ZERO))
    out = u._attraction(jr.sqr())
    for c, rho0, s in u.repellers:
        if c == center:
            rho = jr - Jet(Iv.exact(s)) if s else jr
            out = out + u._repulsion(rho, rho0, jr.sqr())
    return out


def check_ring(u: Potential, ring) -> str:
    """Exactly one root r* of f' in the ring's radius interval; returns its radial type.

    On a circle ``|q - c| = r*`` around a repeller's centre c that is also the goal, with
    every other term out of reach, grad U = f'(r) (q - c)/r vanishes: a ring of critical
    points. A 1-D Krawczyk test proves the root unique in the interval; the sign of f''
    over it gives the radial type.
    """
    index = ring.get("repeller") if isinstance(ring, dict) else None
    if not (isinstance(index, int) and 0 <= index < len(u.repellers)):
        raise Invalid(f"ring: no repeller {index!r}")
    if tuple(u.goal) != tuple(u.repellers[index][0]):
        raise Invalid("ring: the goal is not the repeller's centre, so U is not radial there")
    lo, hi = (_decimal(v) for v in ring["radius"])
    x = _box_interval(lo, hi)
    if not x.lo > 0.0:
        raise Invalid(f"ring: the radius interval {x} reaches the centre")
    m = x.mid()
    at_m, over = radial(u, index, Iv(m)), radial(u, index, x)
    slope = at_m.h[0].mid()
    if slope == 0.0:
        raise Invalid("ring: f'' vanishes at the midpoint")
    y = Iv(1.0 / slope)
    k = Iv(m) - y * at_m.d[0] + (ONE - y * over.h[0]) * (x - Iv(m))
    if not (Fraction(k.lo) > lo and Fraction(k.hi) < hi):
        raise Invalid(f"ring: the Krawczyk image {k} is not inside ({lo}, {hi})")
    kind = "minimum" if over.h[0].lo > 0.0 else "maximum" if over.h[0].hi < 0.0 else "degenerate"
    if kind != ring.get("radial_type"):
        raise Invalid(f"ring: listed as {ring.get('radial_type')!r}; f'' says {kind!r}")
    return kind


#: Pieces a ring leaf may cut its radial range into to show f' != 0 off the ring's interval.
RING_PIECES = 64


def check_ring_leaf(u: Potential, box, ring) -> None:
    """The critical points in the box are the ring's circle: U is radial over the box (every
    term not at the ring's centre is out of reach) and f' has no root in the box's radial
    range outside the ring's certified interval."""
    index = ring["repeller"]
    center = u.repellers[index][0]
    x = [_box_interval(*b) for b in box]
    qc = [xi - Iv.exact(c) for xi, c in zip(x, center, strict=True)]
    r = (qc[0].sqr() + qc[1].sqr()).sqrt()
    for j, (c, _, _) in enumerate(u.repellers):
        if c != center and not _out_of_reach(u, x, j):
            raise Invalid(f"repeller {j} reaches the box: U is not radial there")
    lo, hi = (_decimal(v) for v in ring["radius"])
    ring_r = _box_interval(lo, hi)
    for a, b in ((r.lo, ring_r.lo), (ring_r.hi, r.hi)):
        if a < b and not _no_root(u, index, a, b):
            raise Invalid(f"f' may vanish for r in [{a!r}, {b!r}], off the ring")


def _out_of_reach(u: Potential, x: list[Iv], j: int) -> bool:
    (cx, cy), rho0, s = u.repellers[j]
    if u.repulsive == "exponential":
        return False
    r = ((x[0] - Iv.exact(cx)).sqr() + (x[1] - Iv.exact(cy)).sqr()).sqrt() - Iv.exact(s)
    return r.lo > Iv.exact(rho0).hi


def _no_root(u: Potential, index: int, a: float, b: float) -> bool:
    """f' excludes 0 on [a, b], by bisection into at most :data:`RING_PIECES` pieces."""
    pending, pieces = [(a, b)], 0
    while pending:
        lo, hi = pending.pop()
        pieces += 1
        if pieces > RING_PIECES:
            return False
        try:
            if radial(u, index, Iv(lo, hi)).d[0].excludes_zero():
                continue
        except Invalid:
            return False
        mid = lo + (hi - lo) / 2
        if not lo < mid < hi:
            return False
        pending += [(lo, mid), (mid, hi)]
    return True


# The certificate -------------------------------------------------------------------------------

def goal_point(scenario: dict, goal) -> tuple[Fraction, Fraction]:
    if goal == "dock":
        c = scenario["dock"]["center"]
    elif isinstance(goal, str) and goal.startswith("fire:") and goal[5:].isdigit():
        fires = scenario.get("fires", [])
        if not 1 <= int(goal[5:]) <= len(fires):
            raise Invalid(f"goal {goal!r}: the scenario has {len(fires)} fires")
        c = fires[int(goal[5:]) - 1]["center"]
    elif isinstance(goal, list) and len(goal) == 2:
        return _decimal(goal[0]), _decimal(goal[1])
    else:
        raise Invalid(f"goal {goal!r} is not 'dock', 'fire:K' or [x, y]")
    return number(c[0]), number(c[1])


def check(cert: dict, scenario_bytes: bytes) -> str:
    """Check a certificate against the scenario file's bytes; the summary line if it holds.

    The tree's shape is checked first (every split inside its box, every leaf naming the box
    the splits give, every point the Krawczyk leaf of exactly one box), then the leaves,
    the rarest reasons first: a broken certificate fails as early as it can.

    Raises
    ------
    Invalid
        At the first thing that does not check, with where it is and why.
    """
    if cert.get("schema") != SCHEMA:
        raise Invalid(f"schema is {cert.get('schema')!r}, not {SCHEMA!r}")
    if cert.get("kind") != "critical-points":
        raise Invalid(f"kind {cert.get('kind')!r} is not one this checker knows")
    digest = hashlib.sha256(scenario_bytes).hexdigest()
    if cert.get("scenario", {}).get("sha256") != digest:
        raise Invalid("the certificate speaks of another scenario file (sha256 differs)")
    scenario = tomllib.loads(scenario_bytes.decode("utf-8"), parse_float=Fraction)
    u = Potential(scenario, goal_point(scenario, cert.get("goal")))
    xmin, xmax, ymin, ymax = (number(b) for b in scenario["arena"]["bounds"])
    points = cert.get("points")
    if not isinstance(points, list) or not all(isinstance(p, dict) for p in points):
        raise Invalid("points must be a list of objects")
    rings = cert.get("rings", [])
    if not isinstance(rings, list):
        raise Invalid("rings must be a list")
    ring_types = [check_ring(u, ring) for ring in rings]
    leaves = _leaves([(xmin, xmax), (ymin, ymax)], cert.get("tree"), points, len(rings))
    for reason in _ORDER:
        for depth, box, node in leaves:
            if node["leaf"] == reason:
                try:
                    _check_leaf(u, box, node, points, rings)
                except Invalid as exc:
                    raise Invalid(f"the {reason} leaf at depth {depth} on {_show(box)}: "
                                  f"{exc}") from None
    kinds = [p["type"] for p in points]
    counts = ", ".join(f"{kinds.count(t)} {t}" for t in sorted(set(kinds))) or "none"
    circles = "".join(f" and a ring of {t} points" for t in ring_types)
    return (f"valid: {len(points)} critical points ({counts}){circles} on the arena for goal "
            f"{cert.get('goal')!r}, {len(leaves)} leaves")


#: The order the leaves are checked in: the rarest reasons first.
_ORDER = ("krawczyk", "body", "pole", "ring", "excluded")


def _leaves(domain, tree, points: list, rings: int = 0) -> list:
    """The leaves as ``(depth, box, node)``, after checking the tree's shape.

    A leaf names its box as the splits give it, each bound written as Python writes the
    exact fraction (``str(Fraction)``: ``-1``, ``9/10``), so the names compare as text.
    """
    out, seen = [], []
    stack = [(0, domain, [[str(lo), str(hi)] for lo, hi in domain], tree)]
    while stack:
        depth, box, text, node = stack.pop()
        if not isinstance(node, dict):
            raise Invalid(f"the node at depth {depth} on {_show(box)} is not an object")
        try:
            at = _shape(node, box, text, points, seen, rings)
        except Invalid as exc:
            raise Invalid(f"the node at depth {depth} on {_show(box)}: {exc}") from None
        if "leaf" in node:
            out.append((depth, box, node))
            continue
        axis = node["split"]
        lo, hi, lo_text, hi_text = list(box), list(box), list(text), list(text)
        lo[axis], hi[axis] = (box[axis][0], at), (at, box[axis][1])
        lo_text[axis], hi_text[axis] = [text[axis][0], str(at)], [str(at), text[axis][1]]
        stack += [(depth + 1, hi, hi_text, node.get("hi")),
                  (depth + 1, lo, lo_text, node.get("lo"))]
    if len(seen) != len(points):
        raise Invalid("every listed point must be the Krawczyk leaf of exactly one box")
    return out


def _shape(node: dict, box, text, points: list, seen: list[int], rings: int
           ) -> Fraction | None:
    """Check one node's shape; a split's point, None for a leaf."""
    if "leaf" in node:
        if node["leaf"] not in _ORDER:
            raise Invalid(f"unknown leaf reason {node['leaf']!r}")
        if node.get("box") != text:
            raise Invalid(f"the leaf names the box {node.get('box')!r}")
        if node["leaf"] == "krawczyk":
            k = node.get("point")
            if not (isinstance(k, int) and 0 <= k < len(points)) or k in seen:
                raise Invalid(f"point {k!r} is not in the listing, or taken")
            if points[k].get("box") != text:
                raise Invalid(f"point {k} names the box {points[k].get('box')!r}")
            seen.append(k)
        if node["leaf"] == "ring" and not (isinstance(node.get("ring"), int)
                                           and 0 <= node["ring"] < rings):
            raise Invalid(f"ring {node.get('ring')!r} is not in the listing")
        return None
    axis, at = node.get("split"), _decimal(node.get("at"))
    if axis not in (0, 1) or not box[axis][0] < at < box[axis][1]:
        raise Invalid(f"split {axis!r} at {at} is not strictly inside the box")
    return at


def _check_leaf(u: Potential, box, node: dict, points: list, rings: list) -> None:
    reason = node["leaf"]
    if reason == "excluded":
        check_excluded(u, box)
    elif reason == "ring":
        check_ring_leaf(u, box, rings[node["ring"]])
    elif reason == "krawczyk":
        point = points[node["point"]]
        kind = check_krawczyk(u, box, point.get("preconditioner"))
        if kind != point.get("type"):
            raise Invalid(f"point {node['point']} is listed as {point.get('type')!r}; "
                          f"the interval Hessian says {kind!r}")
    else:
        (check_pole if reason == "pole" else check_body)(u, box, node.get("repeller"))


def _show(box) -> str:
    return "x".join(f"[{float(lo)!r}, {float(hi)!r}]" for lo, hi in box)


def main(argv: list[str]) -> int:
    if len(argv) != 2:
        print("usage: checker.py CERTIFICATE.json SCENARIO.toml", file=sys.stderr)
        return 2
    try:
        with open(argv[0], encoding="utf-8") as f:
            cert = json.load(f)
        with open(argv[1], "rb") as f:
            scenario = f.read()
    except (OSError, ValueError) as exc:
        print(f"cannot read: {exc}", file=sys.stderr)
        return 2
    try:
        print(check(cert, scenario))
    except (Invalid, KeyError, TypeError, ValueError, ZeroDivisionError, RecursionError) as exc:
        print(f"invalid: {exc}")
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
