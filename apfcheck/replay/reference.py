"""A plain reference stepper, written from the paper's equations and the preset's rules.

This module re-implements one simulation step in readable numpy, one robot at a time, so that
a trajectory witness found by the compiled simulator can be replayed by code that shares none
of it: the force is written here from eq. (2)/(7) and eq. (19), not printed from the SymPy
model; allocation, battery, dock, fires and the idle rule are restated from the scenario's
documented rules.  It uses only the scenario loader (for the scenario and its seeded starts)
and numpy/scipy/cvxpy.  It is slow (a Python loop per robot and step) and meant for replays.

One step ``t -> t + 1``:

1. targets: during the start-up phase the robot's start-up target (``sim.startup_targets``
   when listed, else drawn as below); else a depleted robot rests, a robot below
   ``low_threshold`` seeks the dock, and an available robot seeks its allocated burning fire
   (``fixed-order``: the first fire still burning; ``nearest-energy``: minimum of distance x
   recharge_to / battery over balanced assignments; ``nearest``: its nearest burning fire); a
   robot with no burning fire to seek is idle;
2. the nominal input.  Start-up phase: no potential field, the Robotarium's position
   controller ``u = g (target - q)`` with ``g = 1``, scaled down to norm 0.15 when larger.
   Main loop: the force ``-grad U`` (eq. 19 attraction, eq. 2/7 repulsion inside rho0), cut to
   ``max_speed``; idle and depleted robots get ``u = 0`` (``sim.idle = "stop"``) or only the
   repulsive part (``sim.idle = "avoid"``);
3. the safety filter, if any (the Robotarium certificate, or the linear CBF of §2.6 with trees
   and the speed bound, each as a QP solved with Clarabel).  In the start-up phase the
   published script filters twice: filter, every input above ``max_speed`` scaled to it,
   filter again; without a filter only that clip is applied;
4. motion: single integrator, or unicycle through the projection point with the Robotarium's
   arithmetic: ``v = cos(th) u_x + sin(th) u_y``, ``w = (1 / l) (-sin(th) u_x + cos(th) u_y)``
   clipped to ``max_angular_speed``, then every step the wheel round trip (``v, w`` to wheel
   speeds ``1 / (2 r) (2 v -+ b w)``, each clipped to ``max_wheel_speed``, and back,
   ``v = r / 2 (L + R)``, ``w = r / b (R - L)``; skipped with ``robots.wheel_round_trip =
   false``), Euler ``x + dt cos(th) v``, heading wrapped with ``atan2``;
5. battery decay and costs, low crossing, recharge in the dock;
6. fire reduction by robots within the fire radius.

Three scoring rules follow the scenario's keys, as documented for its format: the fire-zone and
dock tests use the control points after the motion (``sim.zone_test = "post-step"``) or those
the step started from (``"pre-step"``); a low robot in the dock is recharged before the fire
update (``energy.recharge_order = "before-fires"``) or after it (``"after-fires"``, so the
extinguish freeze of that step still counts it as low); and every burning fire with robots in
its radius burns down (``fire.burn = "every"``) or only the first fire still burning, in list
order (``"current"``).

Initial headings and start-up targets are the scenario's ``robots.headings`` (unicycles only)
and ``sim.startup_targets`` when it lists them.  Otherwise they follow the scenario format's
documented draw, restated here: a second stream of the seed, ``numpy.random.default_rng([seed,
1])``, gives first one heading per robot uniform in ``[-pi, pi)`` (unicycles only; single
integrators have heading 0 and draw none), then one target per robot uniform in ``[-1, 1]^2``
(x, y pairs).  A listed value replaces its draw without shifting the other one.  The
``paper-code`` preset lists the published script's own seed-42 draw; that draw is scenario
data, read from the scenario like the positions, so nothing from :mod:`apfcheck.sim` is
imported here.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from apfcheck.errors import InvalidArgument
from apfcheck.numerics import norm2, row_norms

__all__ = ["ReferenceTrace", "reference_run"]

#: Start-up targets are drawn in this box (the published script's random targets).
_STARTUP_BOX = (-1.0, 1.0, -1.0, 1.0)
#: The Robotarium's ``si_position_controller`` defaults that drive the start-up phase: gain
#: in x and y, and the norm its output is scaled down to.
_STARTUP_GAIN = 1.0
_STARTUP_LIMIT = 0.15
#: Robotarium certificate constants: gamma, safety radius, per-robot input magnitude limit.
_ROBOTARIUM = (100.0, 0.17, 0.2)
#: Above this many candidate assignments the brute-force allocation hands over to scipy.
_BRUTE_FORCE_LIMIT = 200_000


@dataclass(frozen=True)
class ReferenceTrace:
    """States of a reference replay, row ``t`` = state after ``t`` steps.

    Parameters
    ----------
    positions, control_points
        Shape (T + 1, N, 2).
    headings, battery
        Shape (T + 1, N).
    intensity
        Shape (T + 1, F).
    targets
        Shape (T + 1, N, 2): the goal pursued during the step that led to row ``t``
        (row 0 repeats row 1's start-up or first goal).
    modes
        Shape (T + 1, N), strings ``seek``, ``extinguish``, ``return``, ``idle``,
        ``depleted``, ``startup`` (the mode of the step that led to row ``t``).
    """

    positions: np.ndarray
    control_points: np.ndarray
    headings: np.ndarray
    battery: np.ndarray
    intensity: np.ndarray
    targets: np.ndarray
    modes: np.ndarray

    @property
    def steps_run(self) -> int:
        """Number of steps taken."""
        return self.positions.shape[0] - 1

    def prefix(self, steps: int | None) -> ReferenceTrace:
        """The trace a replay stopped after ``steps`` steps (at least 1) would give.

        A step never looks at where the replay will stop, so the first rows of a longer
        replay are those of a shorter one: ``reference_run(s, steps=k)`` equals
        ``reference_run(s).prefix(k)``, array for array (the mode strings keep their own
        width).  ``None``, or ``steps`` at or past the end, gives the trace itself.

        Examples
        --------
        >>> from apfcheck.scenario import load_scenario
        >>> tr = reference_run(load_scenario("paper"), steps=5)
        >>> tr.prefix(2).steps_run, tr.prefix(None) is tr
        (2, True)
        """
        if steps is None or int(steps) >= self.steps_run:
            return self
        k = int(steps)
        if k < 1:
            # A replay of no step shows no target or mode yet; this trace has them.
            raise InvalidArgument(f"prefix needs steps >= 1, got steps={steps!r}")
        return ReferenceTrace(
            positions=self.positions[:k + 1], control_points=self.control_points[:k + 1],
            headings=self.headings[:k + 1], battery=self.battery[:k + 1],
            intensity=self.intensity[:k + 1], targets=self.targets[:k + 1],
            modes=np.array(self.modes[:k + 1].tolist()))


def _repellers(s, others: np.ndarray, i: int) -> list[tuple[float, float, float, float]]:
    """(cx, cy, offset, rho0) of everything robot ``i`` is repelled by."""
    pot = s.potential
    surface = pot.distance == "surface"
    out = [(t.center[0], t.center[1], (t.radius + s.robots.radius) if surface else 0.0,
            pot.rho0) for t in s.trees]
    if pot.fires_repel:
        out += [(f.center[0], f.center[1], 0.0, r0) for r0 in pot.fire_rho0 for f in s.fires]
    if pot.robots_repel:
        off = 2 * s.robots.radius if surface else 0.0
        out += [(float(q[0]), float(q[1]), off, pot.rho0) for j, q in enumerate(others)
                if j != i]
    return out


def apf_velocity(s, q, goal, others: np.ndarray, i: int, *, attract: bool = True
                 ) -> tuple[float, float]:
    """``-grad U`` at ``q`` for robot ``i`` (eq. 19 + eq. 7), before the speed cap.

    ``U_att = k_att/2 ||q - g||^2`` and, inside ``rho0``, ``U_rep = k_rep/2 (1/rho - 1/rho0)^2``
    with ``rho = ||q - c|| - offset``, so ``-grad U_rep = k_rep (1/rho - 1/rho0) / rho^2 *
    (q - c) / ||q - c||``.  At a pole (``rho = 0``) there is no direction: returns (0, 0).

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> apf_velocity(load_scenario("paper"), (0.5, 0.5), (0.0, 0.0), np.zeros((0, 2)), 0)
    (-0.5, -0.5)
    """
    pot = s.potential
    if pot.attractive != "quadratic" or pot.repulsive != "khatib":
        return _family_velocity(s, q, goal, others, i, attract=attract)
    k_att, k_rep = s.potential.k_att, s.potential.k_rep
    x, y = float(q[0]), float(q[1])
    ux = -k_att * (x - goal[0]) if attract else 0.0
    uy = -k_att * (y - goal[1]) if attract else 0.0
    for cx, cy, off, rho0 in _repellers(s, others, i):
        dist = math.hypot(x - cx, y - cy)
        rho = dist - off
        if rho > rho0:
            continue
        if dist == 0.0 or rho == 0.0:
            return 0.0, 0.0
        mag = k_rep * (1.0 / rho - 1.0 / rho0) / rho ** 2
        ux += mag * (x - cx) / dist
        uy += mag * (y - cy) / dist
    return ux, uy


def _family_velocity(s, q, goal, others: np.ndarray, i: int, *, attract: bool
                     ) -> tuple[float, float]:
    """``-grad U`` for the other potential families, from the mpmath reference of
    :mod:`apfcheck.potential.reference` (each family restated from its source, a user
    expression evaluated from its syntax tree): no SymPy, no generated code. Without
    attraction (the ``avoid`` reading) the attraction's gradient is taken off; a navigation
    function has no separate repulsion, so it gives (0, 0) there."""
    from apfcheck.potential.reference import reference_gradient

    pot = s.potential
    if not attract and pot.repulsive == "navigation-function":
        return 0.0, 0.0
    parked = [(float(p[0]), float(p[1])) for j, p in enumerate(others) if j != i]
    gx, gy = reference_gradient(s, (float(q[0]), float(q[1])), (float(goal[0]), float(goal[1])),
                                parked=parked, dps=30)
    ux, uy = -float(gx), -float(gy)
    if not (math.isfinite(ux) and math.isfinite(uy)):
        return 0.0, 0.0
    if not attract:
        dx, dy = float(q[0]) - goal[0], float(q[1]) - goal[1]
        d = math.hypot(dx, dy)
        k = pot.k_att
        if pot.attractive == "quadratic" or (pot.attractive == "quadratic-conic"
                                             and d <= pot.switch_distance):
            scale = k
        elif d == 0.0:
            scale = 0.0
        else:
            scale = k * (1.0 if pot.attractive == "conic" else pot.switch_distance) / d
        ux, uy = ux + scale * dx, uy + scale * dy
    return ux, uy


def _cap(ux: float, uy: float, vmax: float) -> tuple[float, float]:
    n = math.hypot(ux, uy)
    if n > vmax:
        return ux * vmax / n, uy * vmax / n
    return ux, uy


def _allocate(s, cps: np.ndarray, battery: np.ndarray, burning: list[bool], rule: str
              ) -> list[int]:
    """Fire per robot (-1: none) under allocation ``rule`` (not fixed-order)."""
    low = s.energy.low_threshold
    avail = [i for i in range(len(cps)) if battery[i] >= low and battery[i] > 0]
    fires = [f for f, b in enumerate(burning) if b]
    out = [-1] * len(cps)
    if not avail or not fires:
        return out
    centres = [s.fires[f].center for f in fires]
    if rule == "nearest":
        for i in avail:
            d = [math.dist(cps[i], c) for c in centres]
            out[i] = fires[int(np.argmin(d))]
        return out
    weight = {i: s.energy.recharge_to / battery[i] for i in avail}
    cost = {(i, k): math.dist(cps[i], centres[k]) * weight[i]
            for i in avail for k in range(len(fires))}
    cap = math.ceil(len(avail) / len(fires))
    if len(fires) ** len(avail) <= _BRUTE_FORCE_LIMIT:
        best, best_cost = None, math.inf
        for choice in itertools.product(range(len(fires)), repeat=len(avail)):
            if max(choice.count(k) for k in range(len(fires))) > cap:
                continue
            c = sum(cost[i, k] for i, k in zip(avail, choice, strict=True))
            if c < best_cost:
                best, best_cost = choice, c
        picks = best
    else:
        from scipy.optimize import linear_sum_assignment

        cols = [k for k in range(len(fires)) for _ in range(cap)]
        m = np.array([[cost[i, k] for k in cols] for i in avail])
        _, col = linear_sum_assignment(m)
        picks = [cols[c] for c in col]
    for i, k in zip(avail, picks, strict=True):
        out[i] = fires[k]
    return out


def _robotarium_filter(points: np.ndarray, u_nom: np.ndarray) -> np.ndarray:
    """The Robotarium certificate: min ||u - u_nom||^2 s.t. -2 d_ij.(u_i - u_j) <= gamma h^3,
    one Clarabel solve (the QP written out here, not apfcheck.cbf's)."""
    import clarabel
    from scipy import sparse

    gamma, safety, limit = _ROBOTARIUM
    norms = row_norms(u_nom)[:, None]
    scale = np.where(norms > limit, limit / np.where(norms > 0, norms, 1.0), 1.0)
    u0 = (u_nom * scale).ravel()
    n = len(points)
    if n < 2:
        return u0.reshape(n, 2)
    rows, rhs = [], []
    for i in range(n):
        for j in range(i + 1, n):
            d = points[i] - points[j]
            h = float(d @ d) - safety ** 2
            row = np.zeros(2 * n)
            row[2 * i: 2 * i + 2] = -2 * d
            row[2 * j: 2 * j + 2] = 2 * d
            rows.append(row)
            rhs.append(gamma * h ** 3)
    p = sparse.csc_matrix(2.0 * sparse.eye(2 * n))
    a = sparse.csc_matrix(np.array(rows))
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = 1e-10
    sol = clarabel.DefaultSolver(p, -2.0 * u0, a, np.array(rhs),
                                 [clarabel.NonnegativeConeT(len(rhs))], settings).solve()
    if str(sol.status) not in ("Solved", "AlmostSolved"):
        return np.zeros((n, 2))
    return np.asarray(sol.x, dtype=float).reshape(n, 2)


def _solve_qp(u0: np.ndarray, rows: list, rhs: list, speed: float | None) -> np.ndarray | None:
    """min ||u - u0||^2 s.t. rows.u <= rhs and ||u_i|| <= speed, one Clarabel solve."""
    import clarabel
    from scipy import sparse

    m = len(u0)
    a_rows, b, cones = list(rows), list(rhs), []
    if rows:
        cones.append(clarabel.NonnegativeConeT(len(rows)))
    if speed is not None:
        for i in range(m // 2):
            for k, sign in ((None, 0.0), (2 * i, -1.0), (2 * i + 1, -1.0)):
                row = np.zeros(m)
                if k is not None:
                    row[k] = sign
                a_rows.append(row)
                b.append(speed if k is None else 0.0)
            cones.append(clarabel.SecondOrderConeT(3))
    if not a_rows:
        return u0
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = 1e-10
    sol = clarabel.DefaultSolver(sparse.csc_matrix(2.0 * sparse.eye(m)), -2.0 * u0,
                                 sparse.csc_matrix(np.array(a_rows)), np.array(b), cones,
                                 settings).solve()
    if str(sol.status) not in ("Solved", "AlmostSolved"):
        return None
    return np.asarray(sol.x, dtype=float)


def _cbf_filter(s, points: np.ndarray, u_nom: np.ndarray) -> np.ndarray:
    """The linear CBF of §2.6: 2 d.(u_i - u_j) >= -alpha (|d|^2 - d_min^2) per pair, the same
    against every tree (r_safe = tree + robot radius), and ||u_i|| <= max_speed.  With
    ``cbf.variant`` ``"decentralised"`` or ``"per-robot"`` each robot holds its own side of a
    pair condition, with half or all of alpha h.

    ``alpha`` and ``d_min`` are the scenario's ``cbf.alpha`` and ``cbf.d_min`` (two robot radii
    when unset), read as scenario data like everything else here."""
    n = len(points)
    alpha = float(s.cbf.alpha)
    d_min = 2 * s.robots.radius if s.cbf.d_min is None else float(s.cbf.d_min)
    variant = s.cbf.variant
    rows, rhs = [], []
    for i in range(n):
        for j in range(i + 1, n):
            d = points[i] - points[j]
            h = alpha * (float(d @ d) - d_min ** 2)
            if variant == "centralised":
                row = np.zeros(2 * n)
                row[2 * i: 2 * i + 2] = -2 * d
                row[2 * j: 2 * j + 2] = 2 * d
                rows.append(row)
                rhs.append(h)
                continue
            # One QP per robot, each holding its own side of the pair condition: half of
            # alpha h each (decentralised), or the whole of it (§2.6's per-robot QP).
            share = 0.5 if variant == "decentralised" else 1.0
            for k, sign in ((i, -2.0), (j, 2.0)):
                row = np.zeros(2 * n)
                row[2 * k: 2 * k + 2] = sign * d
                rows.append(row)
                rhs.append(share * h)
        for t in s.trees:
            d = points[i] - np.asarray(t.center)
            row = np.zeros(2 * n)
            row[2 * i: 2 * i + 2] = -2 * d
            rows.append(row)
            rhs.append(alpha * (float(d @ d) - (t.radius + s.robots.radius) ** 2))
    u = _solve_qp(u_nom.ravel(), rows, rhs, s.robots.max_speed)
    return np.zeros_like(u_nom) if u is None else u.reshape(n, 2)


def _startup_draws(s) -> tuple[np.ndarray, np.ndarray]:
    """Initial headings (N,) and start-up targets (N, 2): listed, or the documented draw.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> s = load_scenario("paper-code")
    >>> head, targets = _startup_draws(s)
    >>> head.tolist() == list(s.robots.headings), targets.tolist() == [
    ...     list(p) for p in s.sim.startup_targets]
    (True, True)
    """
    # The documented draw: a second stream of the seed gives headings (unicycles only), then
    # start-up targets; a listed value replaces its own draw only.
    rng = np.random.default_rng([s.sim.seed, 1])
    n = s.robots.count
    uni = s.robots.dynamics == "unicycle"
    head = rng.uniform(-np.pi, np.pi, n) if uni else np.zeros(n)
    x0, x1, y0, y1 = _STARTUP_BOX
    targets = rng.uniform([x0, y0], [x1, y1], (n, 2))
    if uni and s.robots.headings is not None:
        head = np.array(s.robots.headings, dtype=float).reshape(n)
    if s.sim.startup_targets is not None:
        targets = np.array(s.sim.startup_targets, dtype=float).reshape(n, 2)
    return head, targets


def _clip_rows(u: np.ndarray, limit: float) -> np.ndarray:
    """Every row of ``u`` (N, 2) with norm above ``limit`` scaled to it, as the Robotarium's
    numpy does (``norm = sqrt(x^2 + y^2)``, ``u *= limit / norm``).

    Examples
    --------
    >>> _clip_rows(np.array([[0.3, 0.4], [0.01, 0.0]]), 0.1).round(12).tolist()
    [[0.06, 0.08], [0.01, 0.0]]
    """
    u = np.array(u, dtype=float)
    for i in range(len(u)):
        norm = norm2(u[i, 0], u[i, 1])
        if norm > limit:
            u[i] *= limit / norm
    return u


def _position_controller(q: np.ndarray, target: np.ndarray) -> np.ndarray:
    """The Robotarium's ``si_position_controller`` for one robot: ``g (target - q)`` scaled
    down to norm ``_STARTUP_LIMIT`` when larger (no potential field in the start-up phase).

    Examples
    --------
    >>> _position_controller(np.zeros(2), np.array([0.3, 0.4])).round(12).tolist()
    [0.09, 0.12]
    """
    u = np.array([_STARTUP_GAIN * (target[0] - q[0]), _STARTUP_GAIN * (target[1] - q[1])])
    return _clip_rows(u[None, :], _STARTUP_LIMIT)[0]


def _unicycle_step(x: float, y: float, th: float, ux: float, uy: float, rob, dt: float
                   ) -> tuple[float, float, float]:
    """One Euler step of a unicycle driven through its projection point, with the Robotarium's
    arithmetic and its every-step wheel round trip (see the module docstring, item 4).

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> rob = load_scenario("paper-code").robots
    >>> x, y, th = _unicycle_step(0.0, 0.0, 0.0, 0.1, 0.0, rob, 0.033)
    >>> round(x, 12), y, th
    (0.0033, 0.0, 0.0)
    """
    c, sn = math.cos(th), math.sin(th)
    v = c * ux + sn * uy
    w = (1.0 / rob.projection_distance) * (-sn * ux + c * uy)
    w = min(max(w, -rob.max_angular_speed), rob.max_angular_speed)
    r, b, cap = rob.wheel_radius, rob.base_length, rob.max_wheel_speed
    left = 1.0 / (2.0 * r) * (2.0 * v - b * w)
    right = 1.0 / (2.0 * r) * (2.0 * v + b * w)
    if rob.wheel_round_trip:
        left, right = min(max(left, -cap), cap), min(max(right, -cap), cap)
        v = r / 2.0 * (left + right)
        w = r / b * (right - left)
    th = th + dt * w
    return x + dt * c * v, y + dt * sn * v, math.atan2(math.sin(th), math.cos(th))


def _recharge(s, batt: np.ndarray, i: int, point: np.ndarray) -> None:
    """A low robot whose zone-test point is within the dock radius is set to ``recharge_to``."""
    en = s.energy
    if batt[i] < en.low_threshold and math.dist(point, s.dock.center) <= s.dock.radius:
        batt[i] = en.recharge_to


@dataclass(frozen=True)
class _Rules:
    """The readings one replay runs under, and the robots' control-point offset."""

    idle: str
    zone: str
    recharge: str
    burn: str
    allocation: str
    projection: float | None  # unicycles: distance of the control point; None: points

    def cp_of(self, p: np.ndarray, th: np.ndarray) -> np.ndarray:
        if self.projection is None:
            return p.copy()
        return p + self.projection * np.stack([np.cos(th), np.sin(th)], axis=-1)


def _inputs(s, rules: _Rules, cps: np.ndarray, batt: np.ndarray, burning: list[bool],
            assign: list[int], start_targets) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Each robot's mode, goal and capped APF input (``start_targets``: the start-up step)."""
    rob, en = s.robots, s.energy
    n = rob.count
    first = next((f for f in range(len(s.fires)) if burning[f]), -1)
    u = np.zeros((n, 2))
    tgt = np.zeros((n, 2))
    modes = []
    for i in range(n):
        q = cps[i]
        if start_targets is not None:
            mode, goal = "startup", start_targets[i]
        elif batt[i] <= 0:
            mode, goal = "depleted", q
        elif batt[i] < en.low_threshold:
            mode, goal = "return", np.asarray(s.dock.center, dtype=float)
        else:
            f = first if rules.allocation == "fixed-order" else assign[i]
            if f < 0 or not burning[f]:
                mode, goal = "idle", q
            else:
                goal = np.asarray(s.fires[f].center, dtype=float)
                inside = math.hypot(*(q - goal)) <= s.fires[f].radius
                mode = "extinguish" if inside else "seek"
        modes.append(mode)
        tgt[i] = goal
        if start_targets is not None:
            u[i] = _position_controller(q, goal)
            continue
        if mode in ("idle", "depleted"):
            if rules.idle == "avoid" and mode == "idle":
                u[i] = _cap(*apf_velocity(s, q, goal, cps, i, attract=False), rob.max_speed)
            continue
        u[i] = _cap(*apf_velocity(s, q, goal, cps, i), rob.max_speed)
    return u, tgt, modes


def _filtered(s, cps: np.ndarray, u: np.ndarray, startup: bool) -> np.ndarray:
    """The scenario's safety filter applied to ``u`` (at start-up: filter, clip, filter)."""

    def once(v: np.ndarray) -> np.ndarray:
        if s.sim.filter == "robotarium":
            return _robotarium_filter(cps, v)
        if s.sim.filter == "cbf":
            return _cbf_filter(s, cps, v)
        return v

    u = once(u)
    if startup:  # the script's start-up loop clips to max_speed between the two filters
        u = once(_clip_rows(u, s.robots.max_speed))
    return u


def _move(s, rules: _Rules, pos: np.ndarray, head: np.ndarray, u: np.ndarray) -> None:
    """One step of every robot's dynamics, in place."""
    rob, dt = s.robots, s.sim.dt
    for i in range(rob.count):
        if rules.projection is not None:
            pos[i, 0], pos[i, 1], head[i] = _unicycle_step(
                pos[i, 0], pos[i, 1], head[i], u[i, 0], u[i, 1], rob, dt)
        else:
            pos[i] = pos[i] + dt * u[i]


def _energy_and_fires(s, rules: _Rules, pos: np.ndarray, old: np.ndarray, batt: np.ndarray,
                      inten: np.ndarray, zone_pts: np.ndarray) -> None:
    """Battery costs, recharging and fire reduction of one step, in place."""
    en, fr, n = s.energy, s.fire, s.robots.count
    for i in range(n):
        cost = en.decay_per_step + en.distance_cost * math.hypot(*(pos[i] - old[i]))
        if en.obstacle_cost > 0 and any(
                math.dist(pos[i], tr.center) < s.potential.rho0 for tr in s.trees):
            cost += en.obstacle_cost
        batt[i] = max(batt[i] - cost, 0.0)
        if rules.recharge == "before-fires":
            _recharge(s, batt, i, zone_pts[i])
    frozen = fr.pause_when_any_low and bool(np.any(batt < en.low_threshold))
    if not frozen:
        burn = [f for f in range(len(s.fires)) if inten[f] > fr.threshold]
        if rules.burn == "current":
            burn = burn[:1]  # only the current fire: the first still burning
        for f in burn:
            fire = s.fires[f]
            near = [i for i in range(n) if batt[i] > 0
                    and math.dist(zone_pts[i], fire.center) <= fire.radius]
            for i in near:
                if en.extinguish_cost > 0:
                    batt[i] = max(batt[i] - en.extinguish_cost, 0.0)
            if near:
                inten[f] = max(inten[f] - fr.reduction_rate * len(near), 0.0)
    if rules.recharge == "after-fires":
        for i in range(n):
            _recharge(s, batt, i, zone_pts[i])


def reference_run(s, *, steps: int | None = None, idle: str | None = None,
                  allocation: str | None = None) -> ReferenceTrace:
    """Replay scenario ``s`` step by step with the reference rules (see the module docstring).

    Parameters
    ----------
    s
        A :class:`~apfcheck.scenario.Scenario`.
    steps
        Stop after this many steps in total (start-up included); default: the scenario's own
        end (``startup_steps + steps``, or when every fire is out if ``stop_when_fires_out``).
    idle, allocation
        Replay under another reading of the idle rule (``"stop"`` or ``"avoid"``) or of the
        allocation rule (``"nearest"``, ``"nearest-energy"``, ``"fixed-order"``) than the
        scenario's own (``sim.idle``, default ``"stop"``; ``sim.allocation``).

    Raises
    ------
    InvalidArgument
        If the scenario uses a safety filter this stepper does not restate, or a reading is
        unknown.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> tr = reference_run(load_scenario("paper"), steps=3)
    >>> tr.positions.shape, tr.steps_run
    ((4, 5, 2), 3)
    """
    from apfcheck.scenario import initial_positions

    if s.sim.filter not in ("none", "robotarium", "cbf"):
        raise InvalidArgument(f"the reference stepper restates filters none, robotarium and "
                              f"cbf, got sim.filter={s.sim.filter!r}")
    rob, en, fr = s.robots, s.energy, s.fire
    idle_rule = idle if idle is not None else s.sim.idle
    alloc = allocation if allocation is not None else s.sim.allocation
    if idle_rule not in ("stop", "avoid"):
        raise InvalidArgument(f"idle must be 'stop' or 'avoid', got idle={idle_rule!r}")
    if alloc not in ("nearest", "nearest-energy", "fixed-order"):
        raise InvalidArgument(f"allocation must be nearest, nearest-energy or fixed-order, got "
                              f"allocation={alloc!r}")
    rules = _Rules(idle_rule, s.sim.zone_test, en.recharge_order, fr.burn, alloc,
                   rob.projection_distance if rob.dynamics == "unicycle" else None)
    n = rob.count
    pos = np.array(initial_positions(s), dtype=float)
    head, start_targets = _startup_draws(s)
    batt = np.array(rob.battery, dtype=float).reshape(-1)
    if batt.size == 1:
        batt = np.full(n, float(batt[0]))
    inten = np.array([f.intensity for f in s.fires], dtype=float)
    total = s.sim.startup_steps + s.sim.steps
    limit = total if steps is None else min(int(steps), total)
    rows = {"pos": [pos.copy()], "head": [head.copy()], "cp": [rules.cp_of(pos, head)],
            "batt": [batt.copy()], "int": [inten.copy()], "tgt": [], "mode": []}
    assign = [-1] * n
    prev_key = None
    t = 0
    while t < limit:
        startup = t < s.sim.startup_steps
        cps = rules.cp_of(pos, head)
        burning = [bool(v > fr.threshold) for v in inten]
        if not startup and rules.allocation != "fixed-order":
            key = (tuple(bool(b >= en.low_threshold and b > 0) for b in batt), tuple(burning))
            if key != prev_key:
                assign = _allocate(s, cps, batt, burning, rules.allocation)
                prev_key = key
        targets = start_targets if startup else None
        u, tgt, modes = _inputs(s, rules, cps, batt, burning, assign, targets)
        u = _filtered(s, cps, u, startup)
        old = pos.copy()
        _move(s, rules, pos, head, u)
        # The zone and dock tests read the points the step started from, or the new ones.
        zone_pts = cps if rules.zone == "pre-step" else rules.cp_of(pos, head)
        cps = rules.cp_of(pos, head)
        if not startup:
            _energy_and_fires(s, rules, pos, old, batt, inten, zone_pts)
        t += 1
        rows["pos"].append(pos.copy())
        rows["head"].append(head.copy())
        rows["cp"].append(cps.copy())
        rows["batt"].append(batt.copy())
        rows["int"].append(inten.copy())
        rows["tgt"].append(tgt)
        rows["mode"].append(modes)
        if s.sim.stop_when_fires_out and t > s.sim.startup_steps and np.all(
                inten <= fr.threshold):
            break
    tgts = np.array(rows["tgt"][:1] + rows["tgt"]) if rows["tgt"] else np.zeros((1, n, 2))
    modes = np.array(rows["mode"][:1] + rows["mode"]) if rows["mode"] else np.full(
        (1, n), "startup")
    return ReferenceTrace(
        positions=np.array(rows["pos"]), control_points=np.array(rows["cp"]),
        headings=np.array(rows["head"]), battery=np.array(rows["batt"]),
        intensity=np.array(rows["int"]), targets=tgts, modes=modes)
