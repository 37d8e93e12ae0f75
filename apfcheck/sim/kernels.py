"""The simulator's compiled hot path: one step for every scenario of a batch, no Python loops.

This module owns the step semantics (targets, APF force, saturation, dynamics, battery, fires,
dock, checks, event logging); :mod:`apfcheck.sim.loop` owns the arrays and the calls.  The force
comes from :mod:`apfcheck.sim._force_generated`, printed from the SymPy potential, so no formula
is restated here.  The functions are compiled with numba when it is installed; without it the
very same code runs as plain Python (slow, identical results up to floating-point
contraction), so there is one implementation of the step, not two.

Order of one step ``t -> t + 1`` (documented because the published script fixes it implicitly):

1. targets and modes from the state at ``t`` (start-up target, dock when low, else the
   assigned fire; ``fixed-order`` = first fire still burning);
2. APF force ``-grad U`` at each control point, scaled to norm ``max_speed`` when larger;
3. (outside this module) the optional safety filter;
4. motion: single integrator ``p += dt u``, or unicycle through the projection point with
   ``|w| <= max_angular_speed`` and the wheel cap;
5. battery: decay plus optional distance/obstacle costs; low-battery crossing; a low robot
   whose control point is within the dock radius is set to ``recharge_to``;
6. fires: each robot within a burning fire's radius lowers it by ``reduction_rate`` (paused
   while any robot is low when ``fire.pause_when_any_low``); out at ``<= threshold``.
   ``fire.burn = "current"`` lowers only the first fire still burning; with
   ``energy.recharge_order = "after-fires"`` the recharge of step 5 comes after this one; with
   ``sim.zone_test = "pre-step"`` the zone and dock tests use the control points at ``t``;
7. checks at ``t + 1``: Robotarium collision, body overlap, trees, bounds, stuck.

A robot whose APF force is not finite at ``t`` (it sits on a pole) is held still and logged
once as a ``non_finite_force`` event at step ``t``.

No battery is drawn and no fire burns down during the start-up phase.
"""

from __future__ import annotations

import math

import numpy as np

from apfcheck.cbf.compiled import qp_slot, robotarium_qp
from apfcheck.numerics import norm2, norm_from_squares, register_with_numba
from apfcheck.sim import _force_generated
from apfcheck.sim.state import (
    A_ARENA,
    A_ARENA_I,
    A_ARENA_T,
    A_COLL,
    A_GAP,
    A_PAIR,
    A_TREE,
    MAX_EVENTS,
    ROBOTARIUM_GAMMA,
    ROBOTARIUM_SAFETY_RADIUS,
    STUCK_PROGRESS,
    STUCK_WINDOW_STEPS,
    EventKind,
    Mode,
    P,
)

__all__ = ["HAVE_NUMBA", "advance", "apply_all", "check_state", "copy_events", "nominal_all"]

# The force: the paper's generated one, unless apfcheck.sim.kernel_cache.load_kernels builds
# a copy of this module for another family, in which case it presets ``_FORCE`` (that
# family's generated module) and ``_FORCE_ON_DISK`` in the copy's namespace before running
# it.  numba's disk cache is keyed by the file, not by the force a copy was built with, so a
# copy is cached only when it was loaded from a file in its own cache folder; else it is
# compiled in memory.
_gen = globals().get("_FORCE") or _force_generated
_CACHE = _gen is _force_generated or bool(globals().get("_FORCE_ON_DISK"))

try:  # numba is optional: it only makes the same code fast.
    import numba

    HAVE_NUMBA = True
    # The generated force code and the kernels call apfcheck.numerics' norms.
    register_with_numba()
    _OPTIONS = {"cache": _CACHE, "nogil": True, "error_model": "numpy"}
    try:
        from numba.core.options import DefaultOptions

        # The kernels never allocate, so they need no reference-counting runtime.  With it,
        # each array handed to a helper costs an atomic incref/decref pair per call: perf put
        # 58 % of a batch run in NRT_incref/NRT_decref.  `_nrt` is numba's (long-standing but
        # private) switch; a numba without it just runs slower.
        if hasattr(DefaultOptions, "_nrt"):
            _OPTIONS["_nrt"] = False
        _INLINE = {"forceinline": True} if hasattr(DefaultOptions, "forceinline") else {}
    except ImportError:  # pragma: no cover - depends on numba's internals
        _INLINE = {}

    def _jit(fn):
        return numba.njit(**_OPTIONS)(fn)

    def _jit_inline(fn):
        # LLVM-level inlining of the per-step phases into their loops: same code, no call.
        return numba.njit(**_INLINE, **_OPTIONS)(fn)
except ImportError:  # pragma: no cover - exercised only where numba is absent
    HAVE_NUMBA = False

    def _jit(fn):
        return fn

    _jit_inline = _jit


_grad_att = _jit(_gen.grad_att)
# Whether every repulsive term is exactly 0 beyond rho0 (so far repellers may be skipped).
_FINITE_REACH = bool(_gen.FINITE_REACH)
_rep_rho = _jit(_gen.rep_rho)
_grad_rep_inside = _jit(_gen.grad_rep_inside)

# IntEnum members become plain ints so numba sees constants.
_SEEK, _EXT, _RET, _CHG, _IDLE, _DEPL, _START = (int(m) for m in Mode)
_EV_COLL = int(EventKind.COLLISION)
_EV_BOUND = int(EventKind.BOUNDARY)
_EV_WHEEL = int(EventKind.WHEEL)
_EV_TREE = int(EventKind.TREE)
_EV_LOW = int(EventKind.LOW_BATTERY)
_EV_RECH = int(EventKind.RECHARGE)
_EV_OUT = int(EventKind.FIRE_OUT)
_EV_DEPL = int(EventKind.DEPLETED)
_EV_STUCK = int(EventKind.STUCK)
_EV_OVL = int(EventKind.BODY_OVERLAP)
_EV_NONFIN = int(EventKind.NON_FINITE_FORCE)
_MAXE = MAX_EVENTS
_WINDOW = STUCK_WINDOW_STEPS
_PROGRESS = STUCK_PROGRESS
# Relative slack of the square-root-free distance prefilter: far above rounding (1e-16),
# far below any geometry of interest.
_SLACK = 1.0 + 1e-9
_QP_GAMMA = ROBOTARIUM_GAMMA
_QP_RADIUS = ROBOTARIUM_SAFETY_RADIUS


(_K_ATT, _K_REP, _PAIR_RHO0, _PAIR_OFF, _REPEL, _VMAX, _DT, _DECAY, _LOW, _RECH, _DCOST,
 _OCOST, _ECOST, _RED, _FTHR, _PAUSE, _UNI, _PROJ, _WMAX, _WHEEL, _WR, _BASE, _CDIST, _COFF,
 _CX0, _CX1, _CY0, _CY1, _RR, _DX, _DY, _DR, _AX0, _AX1, _AY0, _AY1, _ORHO, _FIXED, _STARTUP,
 _STOP, _STEPS, _SGAIN, _SLIMIT, _FILTERED, _EXTERNAL, _IDLE_AVOID, _NEAREST, _BURN_CURRENT,
 _ZONES_PRE, _RECH_AFTER, _ROUND_TRIP) = (int(p) for p in P)


@_jit
def _event(b, t, kind, a, c, val, log):
    events, ev_val, ev_count = log
    k = ev_count[b]
    # The buffer grows on demand (see _room); at MAX_EVENTS, overflow is counted, not stored.
    if k < events.shape[1]:
        events[b, k, 0] = t
        events[b, k, 1] = kind
        events[b, k, 2] = a
        events[b, k, 3] = c
        ev_val[b, k] = val
    ev_count[b] = k + 1


@_jit
def _room(b, log, room):
    # False when one more step could log past the current capacity (at most ``room`` events)
    # and the buffer may still grow: the kernel then returns so the caller can grow it.
    cap = log.events.shape[1]
    return cap >= _MAXE or log.ev_count[b] + room <= cap


@_jit
def copy_events(log, new):
    """Copy each scenario's logged events into the larger (zeroed) buffers of the
    :class:`~apfcheck.sim.state.Log` ``new``: only the used rows are touched, so growing costs
    what was logged, not the batch times the capacity."""
    events, ev_val, ev_count = log
    new_events, new_val = new.events, new.ev_val
    cap = events.shape[1]
    for b in range(events.shape[0]):
        for k in range(min(ev_count[b], cap)):
            for c in range(4):
                new_events[b, k, c] = events[b, k, c]
            new_val[b, k] = ev_val[b, k]


@_jit
def _norm(dx, dy):
    # sqrt of the sum of squares (what np.linalg.norm computes), cheaper than hypot; hypot
    # only where the squares overflow or underflow (k_att = 1e200 froze every robot).
    return norm2(dx, dy)


@_jit_inline
def _capped(ux, uy, lim):
    """(ux, uy) scaled down to norm ``lim`` when it is longer."""
    norm = _norm(ux, uy)
    if norm > lim:
        ux *= lim / norm
        uy *= lim / norm
    return ux, uy


@_jit
def _root(d2, dx, dy):
    # sqrt(d2) of a d2 = dx*dx + dy*dy the caller already has, overflow-safe as _norm.
    return norm_from_squares(d2, dx, dy)


@_jit
def _control_point(pos, head, par, b, i):
    if par[b, _UNI] > 0.5:
        lp = par[b, _PROJ]
        return pos[b, i, 0] + lp * math.cos(head[b, i]), pos[b, i, 1] + lp * math.sin(head[b, i])
    return pos[b, i, 0], pos[b, i, 1]


@_jit
def _outside(d2, reach):
    # True when sqrt(d2) > reach beyond any rounding doubt; callers then skip the square root
    # and decide as the exact comparison would.  Undecided cases take the exact path.
    lim = reach * _SLACK
    return reach >= 0.0 and d2 > lim * lim


@_jit
def _rep_reach(rho0, off):
    # Distance beyond which a repeller's term is exactly zero and has no pole, for the
    # prefilter; -1 (never "outside") where that shortcut does not hold.
    return rho0 + off if (rho0 >= 0.0 and off >= 0.0) else -1.0


# What one repeller does to a robot (see _repulsion).
_FAR, _POLE, _PUSH = 0, 1, 2


@_jit_inline
def _repulsion(x, y, cx, cy, off, r0, reach, krep, tx, ty):
    """One repeller's term of ``grad U`` at (x, y): ``(_PUSH, gx, gy)``, ``(_POLE, 0, 0)`` on
    its pole, or ``(_FAR, 0, 0)`` where the term is exactly zero (so nothing is added: adding
    0.0 would turn a -0.0 sum into +0.0)."""
    dx = x - cx
    dy = y - cy
    # Far from the repeller (rho > rho0, no pole): its term is exactly zero.
    if _FINITE_REACH and _outside(dx * dx + dy * dy, reach):
        return _FAR, 0.0, 0.0
    rho = _rep_rho(x, y, cx, cy, off)
    if rho == 0.0 or rho == -off:
        return _POLE, 0.0, 0.0
    if rho <= r0 or not _FINITE_REACH:
        hx, hy = _grad_rep_inside(x, y, cx, cy, off, krep, r0, tx, ty)
        return _PUSH, hx, hy
    return _FAR, 0.0, 0.0


@_jit
def _lsap(na, nc, fw, iw):
    """Minimum-cost assignment of ``na`` rows to ``nc >= na`` columns of the cost in
    ``fw[0][: na * nc]`` (row-major), written to ``iw[1][:na]`` (column per row).

    The shortest-augmenting-path method (Crouse 2016) exactly as scipy's
    ``linear_sum_assignment`` runs it for a wide matrix: same operations in the same order,
    same tie-breaking, so its answer is scipy's, bit for bit.  Returns False when the cost is
    infeasible or not finite (the caller then leaves it to scipy)."""
    cost, u, v, spc = fw[0], fw[1], fw[2], fw[3]
    path, col4row, row4col, sr, sc, remaining = iw[0], iw[1], iw[2], iw[3], iw[4], iw[5]
    minval = np.inf
    for k in range(na * nc):
        if cost[k] < minval:
            minval = cost[k]
    for k in range(na * nc):
        x = cost[k] - minval
        cost[k] = x
        if x != x or x == -np.inf:
            return False
    for i in range(na):
        u[i] = 0.0
        col4row[i] = -1
    for j in range(nc):
        v[j] = 0.0
        path[j] = -1
        row4col[j] = -1
    for cur in range(na):
        # augmenting_path
        min_val = 0.0
        nrem = nc
        for it in range(nc):
            remaining[it] = nc - it - 1
        for k in range(na):
            sr[k] = 0
        for j in range(nc):
            sc[j] = 0
            spc[j] = np.inf
        i = cur
        sink = -1
        while sink == -1:
            index = -1
            lowest = np.inf
            sr[i] = 1
            for it in range(nrem):
                j = remaining[it]
                r = min_val + cost[i * nc + j] - u[i] - v[j]
                if r < spc[j]:
                    path[j] = i
                    spc[j] = r
                if spc[j] < lowest or (spc[j] == lowest and row4col[j] == -1):
                    lowest = spc[j]
                    index = it
            min_val = lowest
            if min_val == np.inf:
                return False
            j = remaining[index]
            if row4col[j] == -1:
                sink = j
            else:
                i = row4col[j]
            sc[j] = 1
            nrem -= 1
            remaining[index] = remaining[nrem]
        # dual update
        u[cur] += min_val
        for k in range(na):
            if sr[k] == 1 and k != cur:
                u[k] += min_val - spc[col4row[k]]
        for j in range(nc):
            if sc[j] == 1:
                v[j] -= min_val - spc[j]
        # augment
        j = sink
        while True:
            i = path[j]
            row4col[j] = i
            j, col4row[i] = col4row[i], j
            if i == cur:
                break
    return True


@_jit
def _assign_one(b, par, fires, pos, batt, inten, assign, fw, iw):
    """``nearest-energy`` for scenario b inside the kernel (single integrator: the control
    points are the centres), computed as :func:`apfcheck.sim.allocation.assign_rows` does.
    Returns False when the compiled solve cannot answer (the caller falls back to Python)."""
    n = pos.shape[1]
    nf = inten.shape[1]
    low = par[b, _LOW]
    rech = par[b, _RECH]
    thr = par[b, _FTHR]
    avail, cols = iw[6], iw[7]
    na = 0
    for i in range(n):
        if batt[b, i] >= low and batt[b, i] > 0.0:
            avail[na] = i
            na += 1
    nb = 0
    for f in range(nf):
        if inten[b, f] > thr:
            nb += 1
    if na == 0 or nb == 0:
        for i in range(n):
            assign[b, i] = -1
        return True
    copies = (na + nb - 1) // nb
    nc = 0
    for f in range(nf):
        if inten[b, f] > thr:
            for _ in range(copies):
                cols[nc] = f
                nc += 1
    cost = fw[0]
    for r in range(na):
        i = avail[r]
        x, y = pos[b, i, 0], pos[b, i, 1]
        w = rech / batt[b, i]
        for c in range(nc):
            fx, fy = fires[b, cols[c], 0], fires[b, cols[c], 1]
            cost[r * nc + c] = _norm(x - fx, y - fy) * w
    if not _lsap(na, nc, fw, iw):
        return False
    for i in range(n):
        assign[b, i] = -1
    col4row = iw[1]
    for r in range(na):
        assign[b, avail[r]] = cols[col4row[r]]
    return True


@_jit_inline
def _nominal_one(b, tb, sv, ch, log, wk):
    """Phase A for scenario b. Returns True when nearest-energy needs a new assignment that
    the kernel does not compute itself (``kassign[b]`` false, or the compiled solve failed)."""
    par, stargets, fires = tb.par, tb.stargets, tb.fires
    pos, head, batt, inten = sv.pos, sv.head, sv.batt, sv.inten
    u_out, flags_robot = sv.u, ch.flags_robot
    n = pos.shape[1]
    t = sv.step[b]
    startup = t < par[b, _STARTUP]
    if not startup and par[b, _FIXED] <= 0.5 and _assignment_due(b, tb, sv, wk):
        return True
    first = -1
    for f in range(inten.shape[1]):
        if inten[b, f] > par[b, _FTHR]:
            first = f
            break
    cps = sv.cps[b]
    for i in range(n):
        cx, cy = _control_point(pos, head, par, b, i)
        cps[i, 0] = cx
        cps[i, 1] = cy
    vmax = par[b, _VMAX]
    for i in range(n):
        x = cps[i, 0]
        y = cps[i, 1]
        if startup:
            mode = _START
            tx, ty = stargets[b, i, 0], stargets[b, i, 1]
        elif batt[b, i] <= 0.0:
            mode = _DEPL
            tx, ty = x, y
        elif batt[b, i] < par[b, _LOW]:
            mode = _RET
            tx, ty = par[b, _DX], par[b, _DY]
        else:
            f = first if par[b, _FIXED] > 0.5 else sv.assign[b, i]
            if f < 0 or inten[b, f] <= par[b, _FTHR]:
                mode = _IDLE
                tx, ty = x, y
            else:
                tx, ty = fires[b, f, 0], fires[b, f, 1]
                d = _norm(x - tx, y - ty)
                mode = _EXT if d <= fires[b, f, 2] else _SEEK
        sv.mode[b, i] = mode
        sv.target[b, i, 0] = tx
        sv.target[b, i, 1] = ty
        # sim.idle: "stop" holds an idle robot still; "avoid" keeps only its repulsive force.
        # A depleted robot always holds still.
        avoid = mode == _IDLE and par[b, _IDLE_AVOID] > 0.5
        if (mode == _IDLE and not avoid) or mode == _DEPL:
            u_out[b, i, 0] = 0.0
            u_out[b, i, 1] = 0.0
            continue
        if startup:
            # The Robotarium's si_position_controller: no potential field in this phase.
            g = par[b, _SGAIN]
            ux = g * (tx - x)
            uy = g * (ty - y)
            ux, uy = _capped(ux, uy, par[b, _SLIMIT])
            if par[b, _FILTERED] < 0.5:
                # Without a filter the script's 0.1 column clip follows directly; with one,
                # the loop runs barrier, clip, barrier.
                ux, uy = _capped(ux, uy, vmax)
            u_out[b, i, 0] = ux
            u_out[b, i, 1] = uy
            continue
        ux, uy, pole = _apf_input(b, i, x, y, tx, ty, avoid, tb.rep, par, cps)
        if pole or not (math.isfinite(ux) and math.isfinite(uy)):
            # At a pole the direction is undefined; holding still is the only honest choice,
            # and it is logged (first time per robot) so no check mistakes it for a quiet run.
            if flags_robot[b, i, 2] == 0:
                flags_robot[b, i, 2] = 1
                _event(b, t, _EV_NONFIN, i, -1, 0.0, log)
            ux = 0.0
            uy = 0.0
        ux, uy = _capped(ux, uy, vmax)
        u_out[b, i, 0] = ux
        u_out[b, i, 1] = uy
    return False


# _assignment_due, _apf_input, _move and _burn are pieces of the phases kept under the
# function-size limit; they are compiled as functions of their own, not force-inlined: LLVM
# still inlines what pays, and force-inlining them cost 1.5 s more of a cold compile
# (20.0 s against 18.6 s CPU for the first paper run) for no measured speed.
@_jit
def _assignment_due(b, tb, sv, wk):
    """Re-assign ``nearest-energy`` in the kernel when the available robots or the burning
    fires changed; True when Python must do it (see :func:`_nominal_one`)."""
    par, batt, inten = tb.par, sv.batt, sv.inten
    prev_avail, prev_burn = sv.prev_avail, sv.prev_burn
    n = batt.shape[1]
    nf = inten.shape[1]
    low = par[b, _LOW]
    thr = par[b, _FTHR]
    changed = False
    for i in range(n):
        a = 1 if (batt[b, i] >= low and batt[b, i] > 0.0) else 0
        if a != prev_avail[b, i]:
            changed = True
    for f in range(nf):
        a = 1 if inten[b, f] > thr else 0
        if a != prev_burn[b, f]:
            changed = True
    if not changed:
        return False
    if wk.kassign[b] == 0 or not _assign_one(b, par, tb.fires, sv.pos, batt, inten, sv.assign,
                                             wk.fw, wk.iw):
        return True
    for i in range(n):
        prev_avail[b, i] = 1 if (batt[b, i] >= low and batt[b, i] > 0.0) else 0
    for f in range(nf):
        prev_burn[b, f] = 1 if inten[b, f] > thr else 0
    return False


@_jit
def _apf_input(b, i, x, y, tx, ty, avoid, rep, par, cps):
    """``-grad U`` at robot i's control point (x, y) toward (tx, ty) (only the repulsion when
    ``avoid``), unsaturated, and whether the point sits on a repeller's pole."""
    krep = par[b, _K_REP]
    pair_off = par[b, _PAIR_OFF]
    pair_rho0 = par[b, _PAIR_RHO0]
    pair_reach = _rep_reach(pair_rho0, pair_off)
    if avoid:
        gx, gy = 0.0, 0.0
    else:
        gx, gy = _grad_att(x, y, tx, ty, par[b, _K_ATT])
    pole = False
    for r in range(rep.shape[1]):
        off, r0 = rep[b, r, 2], rep[b, r, 3]
        hit, hx, hy = _repulsion(x, y, rep[b, r, 0], rep[b, r, 1], off, r0,
                                 _rep_reach(r0, off), krep, tx, ty)
        if hit == _POLE:
            pole = True
        elif hit == _PUSH:
            gx += hx
            gy += hy
    if par[b, _REPEL] > 0.5:
        for j in range(cps.shape[0]):
            if j == i:
                continue
            hit, hx, hy = _repulsion(x, y, cps[j, 0], cps[j, 1], pair_off, pair_rho0,
                                     pair_reach, krep, tx, ty)
            if hit == _POLE:
                pole = True
            elif hit == _PUSH:
                gx += hx
                gy += hy
    return -gx, -gy, pole


@_jit_inline
def _check_one(b, t, tb, sv, ch, log):
    """The validity checks of scenario b on its state at step t (logged at t)."""
    par, trees, pos, head = tb.par, tb.trees, sv.pos, sv.head
    flags_pair, flags_tree, flags_robot, acc, min_barrier = ch
    n = pos.shape[1]
    nm = trees.shape[1]
    rr = par[b, _RR]
    uni = par[b, _UNI] > 0.5
    coff = par[b, _COFF]
    cdist = par[b, _CDIST]
    contact = 2.0 * rr
    contact2 = contact ** 2
    cx0, cx1, cy0, cy1 = par[b, _CX0], par[b, _CX1], par[b, _CY0], par[b, _CY1]
    ax0, ax1, ay0, ay1 = par[b, _AX0], par[b, _AX1], par[b, _AY0], par[b, _AY1]
    # Running minima live in locals and are written back once: same strict "<", same order,
    # so the same step and robots win as with updates in place.
    a_pair, a_pair_i, a_pair_j = acc[b, A_PAIR], -1, -1
    a_coll, a_coll_i, a_coll_j = acc[b, A_COLL], -1, -1
    a_tree, a_tree_i, a_tree_m = acc[b, A_TREE], -1, -1
    a_gap, a_gap_i, a_gap_m = acc[b, A_GAP], -1, -1
    a_arena, a_arena_i = acc[b, A_ARENA], -1
    hmin = np.inf
    for i in range(n):
        xi, yi = pos[b, i, 0], pos[b, i, 1]
        qix, qiy = xi, yi
        if uni:
            qix += coff * math.cos(head[b, i])
            qiy += coff * math.sin(head[b, i])
        for j in range(i + 1, n):
            dx = xi - pos[b, j, 0]
            dy = yi - pos[b, j, 1]
            d2 = dx * dx + dy * dy
            h = d2 - contact2
            if h < hmin:
                hmin = h
            # The centre distance matters only below the running minimum or the contact
            # distance.
            if _outside(d2, max(a_pair, contact)):
                flags_pair[b, i, j, 1] = 0
            else:
                d = _root(d2, dx, dy)
                if d < a_pair:
                    a_pair, a_pair_i, a_pair_j = d, i, j
                over = d < contact
                if over and flags_pair[b, i, j, 1] == 0:
                    _event(b, t, _EV_OVL, i, j, d, log)
                flags_pair[b, i, j, 1] = 1 if over else 0
            c2 = d2
            ex, ey = dx, dy
            if uni:
                # Robotarium checks the points ahead of the robots, not their centres.
                ex = qix - pos[b, j, 0] - coff * math.cos(head[b, j])
                ey = qiy - pos[b, j, 1] - coff * math.sin(head[b, j])
                c2 = ex * ex + ey * ey
            if _outside(c2, cdist + max(a_coll, 0.0)):
                flags_pair[b, i, j, 0] = 0
                continue
            dc = _root(c2, ex, ey)
            gap = dc - cdist
            if gap < a_coll:
                a_coll, a_coll_i, a_coll_j = gap, i, j
            coll = gap < 0.0
            if coll and flags_pair[b, i, j, 0] == 0:
                _event(b, t, _EV_COLL, i, j, dc, log)
            flags_pair[b, i, j, 0] = 1 if coll else 0
        for m in range(nm):
            ex = xi - trees[b, m, 0]
            ey = yi - trees[b, m, 1]
            e2 = ex * ex + ey * ey
            tr = trees[b, m, 2]
            if _outside(e2, max(a_tree, tr + rr + max(a_gap, 0.0))):
                flags_tree[b, i, m] = 0
                continue
            d = _root(e2, ex, ey)
            if d < a_tree:
                a_tree, a_tree_i, a_tree_m = d, i, m
            gap = d - tr - rr
            if gap < a_gap:
                a_gap, a_gap_i, a_gap_m = gap, i, m
            hit = gap < 0.0
            if hit and flags_tree[b, i, m] == 0:
                _event(b, t, _EV_TREE, i, m, gap, log)
            flags_tree[b, i, m] = 1 if hit else 0
        out = xi < cx0 or xi > cx1 or yi < cy0 or yi > cy1
        if out and flags_robot[b, i, 0] == 0:
            _event(b, t, _EV_BOUND, i, -1, 0.0, log)
        flags_robot[b, i, 0] = 1 if out else 0
        margin = min(xi - ax0, ax1 - xi, yi - ay0, ay1 - yi)
        if margin < a_arena:
            a_arena, a_arena_i = margin, i
    _new_minimum(acc, b, A_PAIR, a_pair, t, a_pair_i, a_pair_j)
    _new_minimum(acc, b, A_COLL, a_coll, t, a_coll_i, a_coll_j)
    _new_minimum(acc, b, A_TREE, a_tree, t, a_tree_i, a_tree_m)
    _new_minimum(acc, b, A_GAP, a_gap, t, a_gap_i, a_gap_m)
    if a_arena_i >= 0:
        acc[b, A_ARENA], acc[b, A_ARENA_T], acc[b, A_ARENA_I] = a_arena, t, a_arena_i
    min_barrier[b, t] = hmin


@_jit_inline
def _new_minimum(acc, b, col, value, t, i, other):
    """Write a running minimum this step found (``i >= 0``) into ``acc[b, col:col + 4]``:
    value, step, robot, other robot or tree (the ``A_*`` column layout of
    :mod:`apfcheck.sim.state`)."""
    if i >= 0:
        acc[b, col], acc[b, col + 1], acc[b, col + 2], acc[b, col + 3] = value, t, i, other


@_jit
def _record_one(b, t, tb, sv, tr):
    par, pos, head, batt, inten, mode_now, target_now = (tb.par, sv.pos, sv.head, sv.batt,
                                                         sv.inten, sv.mode, sv.target)
    tr_pos, tr_head, tr_cp, tr_batt, tr_int, tr_mode, tr_tgt = tr
    n = pos.shape[1]
    for i in range(n):
        tr_pos[b, t, i, 0] = pos[b, i, 0]
        tr_pos[b, t, i, 1] = pos[b, i, 1]
        tr_head[b, t, i] = head[b, i]
        cx, cy = _control_point(pos, head, par, b, i)
        tr_cp[b, t, i, 0] = cx
        tr_cp[b, t, i, 1] = cy
        tr_batt[b, t, i] = batt[b, i]
        tr_mode[b, t, i] = mode_now[b, i]
        tr_tgt[b, t, i, 0] = target_now[b, i, 0]
        tr_tgt[b, t, i, 1] = target_now[b, i, 1]
    for f in range(inten.shape[1]):
        tr_int[b, t, f] = inten[b, f]


@_jit
def _dock(b, i, t1, par, sv, log):
    batt, mode_now, cps_all = sv.batt, sv.mode, sv.cps
    # A low robot whose zone-test point (cps_all, see _apply_one) is within the dock radius is
    # recharged; the event keeps the level it had.
    if _norm(cps_all[b, i, 0] - par[b, _DX], cps_all[b, i, 1] - par[b, _DY]) <= par[b, _DR]:
        level = batt[b, i]
        batt[b, i] = par[b, _RECH]
        mode_now[b, i] = _CHG
        _event(b, t1, _EV_RECH, i, -1, level, log)


@_jit_inline
def _apply_one(b, tb, sv, ch, log):
    """Phase B for scenario b: move with velocities u[b], then battery, dock and fires.

    On entry ``cps_all[b]`` holds the control points the step starts from (the nominal phase
    wrote them).  The fire-zone and dock tests read ``cps_all[b]``: with ``sim.zone_test =
    "pre-step"`` it keeps those points, otherwise the motion overwrites it with the new ones.
    With external motion (the robotarium engine, a replayed trace) the robots have already
    moved: ``pos``/``head`` hold the new poses and ``u[b]`` the previous centres (for the
    distance cost).  ``energy.recharge_order = "after-fires"`` recharges after the fires'
    update, so that step's freeze still sees the robot low; ``fire.burn = "current"`` lowers
    only the first fire still burning.
    """
    par, trees = tb.par, tb.trees
    pos, head, batt = sv.pos, sv.head, sv.batt
    stuck_i, stuck_f, minbatt, target_now = sv.stuck_i, sv.stuck_f, sv.minbatt, sv.target
    t1 = sv.step[b] + 1
    startup = sv.step[b] < par[b, _STARTUP]
    for i in range(pos.shape[1]):
        x0, y0 = _move(b, i, t1, par, sv, ch, log)
        if not startup:
            # The battery cost of the step (the robot moved from (x0, y0)), the low and
            # depleted events, and the recharge unless it comes after the fires.
            low = par[b, _LOW]
            dcost = par[b, _DCOST]
            ocost = par[b, _OCOST]
            cost = par[b, _DECAY]
            if dcost != 0.0:
                cost += dcost * _norm(pos[b, i, 0] - x0, pos[b, i, 1] - y0)
            if ocost > 0.0:
                for m in range(trees.shape[1]):
                    if _norm(pos[b, i, 0] - trees[b, m, 0],
                             pos[b, i, 1] - trees[b, m, 1]) < par[b, _ORHO]:
                        cost += ocost
                        break
            before = batt[b, i]
            after = max(before - cost, 0.0)
            batt[b, i] = after
            if before >= low and after < low:
                _event(b, t1, _EV_LOW, i, -1, after, log)
            if before > 0.0 and after <= 0.0:
                _event(b, t1, _EV_DEPL, i, -1, after, log)
            if after < low and not par[b, _RECH_AFTER] > 0.5:
                _dock(b, i, t1, par, sv, log)
    if not startup:
        _burn(b, t1, par, tb.fires, sv, log)
    # Lowest batteries, and the stuck test of every robot seeking a goal.
    for i in range(pos.shape[1]):
        if batt[b, i] < minbatt[b, i, 0]:
            minbatt[b, i, 0] = batt[b, i]
            minbatt[b, i, 1] = t1
        mode = sv.mode[b, i]
        seeking = mode == _SEEK or mode == _RET
        if not seeking:
            stuck_i[b, i] = -1
            continue
        tx, ty = target_now[b, i, 0], target_now[b, i, 1]
        same_goal = stuck_f[b, i, 1] == tx and stuck_f[b, i, 2] == ty
        # The distance to the goal is needed only when a progress window opens or closes.
        if stuck_i[b, i] < 0 or not same_goal:
            # Progress is measured at the new control points, whatever zone_test says.
            cx, cy = _control_point(pos, head, par, b, i)
            stuck_i[b, i] = t1
            stuck_f[b, i, 0] = _norm(cx - tx, cy - ty)
            stuck_f[b, i, 1] = tx
            stuck_f[b, i, 2] = ty
        elif t1 - stuck_i[b, i] >= _WINDOW:
            cx, cy = _control_point(pos, head, par, b, i)
            dist = _norm(cx - tx, cy - ty)
            progress = stuck_f[b, i, 0] - dist
            if progress < _PROGRESS:
                _event(b, t1, _EV_STUCK, i, -1, progress, log)
            stuck_i[b, i] = t1
            stuck_f[b, i, 0] = dist
    # Count the step; done at the step budget, or when every fire is out if asked.
    sv.step[b] = t1
    total = par[b, _STARTUP] + par[b, _STEPS]
    if t1 >= total:
        sv.done[b] = True
    elif par[b, _STOP] > 0.5 and t1 > par[b, _STARTUP]:
        out = True
        for f in range(sv.inten.shape[1]):
            if sv.inten[b, f] > par[b, _FTHR]:
                out = False
        if out:
            sv.done[b] = True


@_jit
def _move(b, i, t1, par, sv, ch, log):
    """Motion of robot i (none with external motion) and, unless the zone tests are
    pre-step, its new zone-test point; returns the centre it started from."""
    u, pos, head = sv.u, sv.pos, sv.head
    dt = par[b, _DT]
    ux = u[b, i, 0]
    uy = u[b, i, 1]
    x0, y0 = pos[b, i, 0], pos[b, i, 1]
    if par[b, _EXTERNAL] > 0.5:
        # pos/head already hold the new state; u holds the previous centres.
        x0, y0 = ux, uy
    elif par[b, _UNI] > 0.5:
        # The Robotarium's arithmetic, operation for operation (si_to_uni_dyn, the wheel
        # round trip of its step, Euler): the closed loop amplifies last-digit differences.
        th = head[b, i]
        c = math.cos(th)
        s = math.sin(th)
        lp = par[b, _PROJ]
        v = c * ux + s * uy
        w = (1.0 / lp) * (-s * ux + c * uy)
        wmax = par[b, _WMAX]
        w = min(max(w, -wmax), wmax)
        wr = par[b, _WR]
        base = par[b, _BASE]
        left = 1.0 / (2.0 * wr) * (2.0 * v - base * w)
        right = 1.0 / (2.0 * wr) * (2.0 * v + base * w)
        cap = par[b, _WHEEL]
        over = abs(left) > cap or abs(right) > cap
        flags_robot = ch.flags_robot
        if over and flags_robot[b, i, 1] == 0:
            _event(b, t1, _EV_WHEEL, i, -1, max(abs(left), abs(right)), log)
        flags_robot[b, i, 1] = 1 if over else 0
        if par[b, _ROUND_TRIP] > 0.5:
            left = min(max(left, -cap), cap)
            right = min(max(right, -cap), cap)
            v = wr / 2.0 * (left + right)
            w = wr / base * (right - left)
        pos[b, i, 0] = x0 + dt * c * v
        pos[b, i, 1] = y0 + dt * s * v
        th = th + dt * w
        head[b, i] = math.atan2(math.sin(th), math.cos(th))
    else:
        pos[b, i, 0] = x0 + dt * ux
        pos[b, i, 1] = y0 + dt * uy
    if not par[b, _ZONES_PRE] > 0.5:
        cx, cy = _control_point(pos, head, par, b, i)
        sv.cps[b, i, 0] = cx
        sv.cps[b, i, 1] = cy
    return x0, y0


@_jit
def _burn(b, t1, par, fires, sv, log):
    """The fires' update of the step (robots in a burning fire's zone lower it), then the
    recharges that come after it."""
    batt, inten, cps_all = sv.batt, sv.inten, sv.cps
    n = batt.shape[1]
    low = par[b, _LOW]
    fthr = par[b, _FTHR]
    frozen = False
    if par[b, _PAUSE] > 0.5:
        for i in range(n):
            if batt[b, i] < low:
                frozen = True
    if not frozen:
        ecost = par[b, _ECOST]
        current_only = par[b, _BURN_CURRENT] > 0.5
        for f in range(inten.shape[1]):
            if inten[b, f] <= fthr:
                continue
            fx, fy, fr = fires[b, f, 0], fires[b, f, 1], fires[b, f, 2]
            count = 0
            for i in range(n):
                if batt[b, i] <= 0.0:
                    continue
                ex = cps_all[b, i, 0] - fx
                ey = cps_all[b, i, 1] - fy
                e2 = ex * ex + ey * ey
                if _outside(e2, fr) or _root(e2, ex, ey) > fr:
                    continue
                count += 1
                if ecost > 0.0:
                    batt[b, i] = max(batt[b, i] - ecost, 0.0)
            if count > 0:
                inten[b, f] = max(inten[b, f] - par[b, _RED] * count, 0.0)
                if inten[b, f] <= fthr:
                    sv.fire_out[b, f] = t1
                    _event(b, t1, _EV_OUT, f, count, inten[b, f], log)
            if current_only:
                break  # the first fire still burning is the current one
    if par[b, _RECH_AFTER] > 0.5:
        for i in range(n):
            if batt[b, i] < low:
                _dock(b, i, t1, par, sv, log)


@_jit
def check_state(tb, sv, ch, log):
    """Run the validity checks on the current state of every scenario (used at t = 0)."""
    for b in range(sv.pos.shape[0]):
        _check_one(b, sv.step[b], tb, sv, ch, log)


@_jit
def nominal_all(tb, sv, ch, log, wk):
    """Phase A for every running scenario; ``need[b]`` says nearest-energy must re-assign."""
    for b in range(sv.pos.shape[0]):
        sv.need[b] = False
        if sv.done[b]:
            continue
        sv.need[b] = _nominal_one(b, tb, sv, ch, log, wk)


@_jit_inline
def _filter_one(b, par, pos, u, cps_all, startup, qp):
    """The Robotarium certificate on u[b] with the compiled exact QP (start-up: barrier, clip,
    barrier), ``qp`` the batch's :class:`~apfcheck.cbf.compiled.QPWork`.  Returns False when
    the compiled solve cannot answer (the caller falls back)."""
    n = pos.shape[1]
    pts = cps_all[b]  # the control points _nominal_one just wrote
    ub = u[b]
    w = qp_slot(qp, b)
    st = robotarium_qp(pts, ub, _QP_GAMMA, _QP_RADIUS, w)
    if st < 0:
        return False
    if startup:
        vmax = par[b, _VMAX]
        for i in range(n):
            ub[i, 0], ub[i, 1] = _capped(ub[i, 0], ub[i, 1], vmax)
        st = robotarium_qp(pts, ub, _QP_GAMMA, _QP_RADIUS, w)
        if st < 0:
            return False
    return True


@_jit_inline
def _certify(b, tb, sv, qw):
    """:func:`_filter_one` on scenario b; on failure ``sv.u[b]`` is restored to the nominal
    input (for the caller's Clarabel path) and False returned.  ``qw`` is the batch's QP work
    arrays and a (B, N, 2) array that keeps the nominal input."""
    u = sv.u
    qp, saved = qw
    # Kept for the fallback: the compiled solve changes u only when it succeeds, but the
    # start-up's second solve follows a clip.
    for i in range(u.shape[1]):
        saved[b, i, 0] = u[b, i, 0]
        saved[b, i, 1] = u[b, i, 1]
    startup = sv.step[b] < tb.par[b, _STARTUP]
    if _filter_one(b, tb.par, sv.pos, u, sv.cps, startup, qp):
        return True
    for i in range(u.shape[1]):
        u[b, i, 0] = saved[b, i, 0]
        u[b, i, 1] = saved[b, i, 1]
    return False


@_jit
def _steps(b, once, tb, sv, ch, log, wk, tr, qw):
    """The one step loop of scenario b: nominal input, certificate, motion and books, checks,
    record.  ``once``: one step with the given ``sv.u`` (no nominal phase, no certificate).
    Otherwise run until done, until a re-assignment Python makes is due (``need``), until the
    event buffer must grow (neither), or, with the Robotarium certificate's work arrays ``qw``
    (None: unfiltered), until its compiled QP gives no verified answer (``fallback``).  The
    ``qw is None`` tests are decided when numba compiles, so the unfiltered kernels never
    compile the QP."""
    while not sv.done[b]:
        if not once:
            if not _room(b, log, wk.room):
                break
            if _nominal_one(b, tb, sv, ch, log, wk):
                sv.need[b] = True
                break
            if qw is not None:
                if not _certify(b, tb, sv, qw):
                    sv.fallback[b] = True
                    break
        _apply_one(b, tb, sv, ch, log)
        t = sv.step[b]
        _check_one(b, t, tb, sv, ch, log)
        if wk.record:
            _record_one(b, t, tb, sv, tr)
        if once:
            break


@_jit
def apply_all(tb, sv, ch, log, wk, tr):
    """Phase B, checks and recording for every running scenario, with given velocities
    ``sv.u``."""
    for b in range(sv.pos.shape[0]):
        _steps(b, True, tb, sv, ch, log, wk, tr, None)


@_jit
def advance(tb, sv, ch, log, wk, tr, qw):
    """Run each scenario until it is done, needs a new assignment Python makes (``need``),
    or its event buffer needs to grow (neither done nor need).  With the Robotarium
    certificate's work arrays ``qw`` (not None) the certificate is solved in the kernel, and a
    scenario also stops with ``fallback`` when the compiled QP gave no verified answer
    (``u`` then holds this step's nominal input for the caller's Clarabel path)."""
    for b in range(sv.pos.shape[0]):
        sv.need[b] = False
        if qw is not None:
            sv.fallback[b] = False
        _steps(b, False, tb, sv, ch, log, wk, tr, qw)
