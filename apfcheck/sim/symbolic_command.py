"""The simulator's APF command as SymPy expressions, and the proof that it is a gradient.

:func:`simulator_command` assembles, for every robot, the nominal velocity the compiled kernel
(:func:`apfcheck.sim.kernels._nominal_one`) computes, term by term: the attraction to its own
goal, one term per static repeller of the kernel's table (:func:`static_repellers`, the rows
of ``BatchState.rep``), then one term per *other* robot ``j != i`` when robots repel, each
switched on by the kernel's own test ``rho <= rho0``.  Every term is the expression the
kernel's force code is printed from (:func:`apfcheck.sim.codegen.generic_terms`), bound to the
scenario's exact numbers; nothing here restates a formula.

:func:`command_is_minus_gradient` then proves, branch by branch, that robot i's command is
``-dJ/dq_i`` for a given joint potential ``J``: the terms of both sides are grouped by the
condition that switches them (a repeller's ``rho <= rho0``, or none), and within each group the
difference must reduce to 0 identically, square roots replaced by symbols bound by their
defining relation.  Equality of every group on its own condition gives equality everywhere, so
the check never evaluates at probe points.  A pair counted twice (or not at all) on either side
leaves that pair's group at a non-zero multiple of its term, and the check names it.

This module reads the simulator's structure; it never runs the simulator.
"""

from __future__ import annotations

from dataclasses import dataclass

import sympy as sp

from apfcheck.errors import InvalidArgument
from apfcheck.potential.families import Family
from apfcheck.potential.symbolic import JointPotentialModel, exact, static_repellers
from apfcheck.scenario.model import Scenario
from apfcheck.sim.codegen import generic_terms

__all__ = ["BranchCheck", "CommandIdentity", "CommandTerm", "SimulatorCommand",
           "command_is_minus_gradient", "reduces_to_zero", "simulator_command"]


@dataclass(frozen=True)
class CommandTerm:
    """One addend of a robot's ``grad`` in the kernel (the command is minus their sum).

    ``source`` names it (``attraction``, ``tree 1``, ``robot 3``...); ``condition`` is the
    kernel's switch ``rho <= rho0`` (``sp.true`` for a term that is always on); ``value`` is the
    ``(x, y)`` addend while the condition holds (0 otherwise).
    """

    source: str
    condition: sp.Basic
    value: tuple[sp.Expr, sp.Expr]


@dataclass(frozen=True)
class SimulatorCommand:
    """Every robot's kernel command as SymPy expressions in ``positions`` and ``goals``.

    ``positions`` is ``(x0, y0, x1, y1, ...)`` and ``goals`` ``(gx0, gy0, ...)``, the symbols
    of :class:`~apfcheck.potential.JointPotentialModel`; ``terms[i]`` lists robot i's addends in
    the kernel's order.
    """

    positions: tuple[sp.Symbol, ...]
    goals: tuple[sp.Symbol, ...]
    terms: tuple[tuple[CommandTerm, ...], ...]

    @property
    def n_robots(self) -> int:
        return len(self.terms)

    def command(self, i: int) -> tuple[sp.Expr, sp.Expr]:
        """Robot i's unsaturated command ``(ux, uy)``, Piecewise where a term switches."""
        out = []
        for axis in (0, 1):
            parts = [t.value[axis] if t.condition is sp.true
                     else sp.Piecewise((t.value[axis], t.condition), (0, True))
                     for t in self.terms[i]]
            out.append(-sp.Add(*parts))
        return out[0], out[1]


def simulator_command(scenario: Scenario, *, n_robots: int | None = None) -> SimulatorCommand:
    """The command the simulator's kernel gives each robot, as SymPy expressions.

    Parameters
    ----------
    scenario
        The scenario whose potential family, gains and repellers the kernel is built with.
    n_robots
        How many robots (default ``robots.count``).

    Returns
    -------
    SimulatorCommand
        For robot i: attraction to ``(gx_i, gy_i)``, every static repeller of the kernel's
        table, then every other robot ``j != i`` once (when ``potential.robots_repel``), each
        with the kernel's switch.  The speed clip and the holding-still rules (a pole, an idle
        or depleted robot) are outside the expression: they scale a command by a factor in
        [0, 1] and are discussed where the command is used.

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> c = simulator_command(load_scenario("paper"), n_robots=2)
    >>> [t.source for t in c.terms[0]]
    ['attraction', 'tree 1', 'tree 2', 'robot 2']
    >>> c.terms[1][0].value
    (-gx1 + x1, -gy1 + y1)
    """
    n = scenario.robots.count if n_robots is None else n_robots
    if not isinstance(n, int) or isinstance(n, bool) or n < 1:
        raise InvalidArgument(f"n_robots must be a positive int, got n_robots={n!r}")
    pot = scenario.potential
    t = generic_terms(Family.from_scenario(scenario))
    x, y, gx, gy, cx, cy, offset, k_att, k_rep, rho0 = t["symbols"]
    joint = JointPotentialModel.from_scenario(scenario, n_robots=n)
    q, g = joint.positions, joint.goals
    gains = {k_att: exact(pot.k_att), k_rep: exact(pot.k_rep)}
    finite_reach = bool(t["finite_reach"])
    statics = [(rep.label, exact(rep.center[0]), exact(rep.center[1]), rep.exact_offset,
                exact(rep.rho0)) for rep in static_repellers(scenario)]
    # The kernel's pair offset and radius (state._static_params): two radii in surface mode.
    pair_offset = 2 * exact(scenario.robots.radius) if pot.distance == "surface" else 0
    per_robot = []
    for i in range(n):
        me = {x: q[2 * i], y: q[2 * i + 1], gx: g[2 * i], gy: g[2 * i + 1], **gains}

        def bind(expr, extra, me=me):
            return sp.sympify(expr).xreplace({**me, **extra})

        terms = [CommandTerm("attraction", sp.true,
                             (bind(t["grad_att"][0], {}), bind(t["grad_att"][1], {})))]
        repellers = list(statics)
        if pot.robots_repel:
            repellers += [(f"robot {j + 1}", q[2 * j], q[2 * j + 1], pair_offset,
                           exact(pot.rho0)) for j in range(n) if j != i]
        for label, ccx, ccy, off, r0 in repellers:
            extra = {cx: ccx, cy: ccy, offset: sp.sympify(off), rho0: r0}
            value = (bind(t["grad_rep_inside"][0], extra), bind(t["grad_rep_inside"][1], extra))
            # The kernel adds the term where rho <= rho0 (FINITE_REACH), else everywhere.
            cond = sp.Le(bind(t["rho"], extra), r0) if finite_reach else sp.true
            terms.append(CommandTerm(label, cond, value))
        per_robot.append(tuple(terms))
    return SimulatorCommand(tuple(q), tuple(g), tuple(per_robot))


@dataclass(frozen=True)
class BranchCheck:
    """One group of one robot's identity: the terms that switch on one condition.

    ``difference`` is ``command - (-dJ/dq_i)`` on this group, reduced ("0" where it holds);
    ``ratio`` is ``(-dJ/dq_i) / command`` on the group when that is a constant other than 1
    (2 for a pair counted twice in J, 0 for one J lacks), else None.
    """

    robot: int
    condition: str
    sources: tuple[str, ...]
    difference: tuple[str, str]
    ratio: str | None

    @property
    def holds(self) -> bool:
        return self.difference == ("0", "0")


@dataclass(frozen=True)
class CommandIdentity:
    """The identity ``command_i = -dJ/dq_i`` for every robot, group by group."""

    branches: tuple[BranchCheck, ...]
    unsupported: tuple[str, ...] = ()
    """Terms of dJ/dq_i whose structure is not ``Piecewise((f, c), (0, True))`` or plain."""

    @property
    def holds(self) -> bool:
        return not self.unsupported and all(b.holds for b in self.branches)

    @property
    def failures(self) -> tuple[BranchCheck, ...]:
        return tuple(b for b in self.branches if not b.holds)

    def describe_failures(self, limit: int = 3) -> str:
        """The first failing groups in words (empty when the identity holds)."""
        words = [f"unsupported term {u}" for u in self.unsupported[:limit]]
        for b in self.failures[:limit]:
            what = (f"-dJ/dq is {b.ratio} times the command" if b.ratio is not None
                    else f"difference {b.difference[0]}")
            words.append(f"robot {b.robot + 1}, {', '.join(b.sources) or 'no command term'} "
                         f"(on {b.condition}): {what}")
        return "; ".join(words)


def _canonical_roots(expr: sp.Expr) -> sp.Expr:
    """Every square root's radicand expanded, so sqrt((a-b)^2) and sqrt((b-a)^2) coincide."""
    return expr.replace(lambda e: e.is_Pow and e.exp.is_Rational and e.exp.q == 2,
                        lambda e: sp.Pow(sp.expand(e.base), e.exp))


def _condition_key(cond: sp.Basic) -> sp.Basic:
    if cond is sp.true:
        return sp.true
    if not isinstance(cond, sp.core.relational.Relational):
        return _canonical_roots(cond)
    rel = cond.canonical
    return type(rel)(sp.expand(_canonical_roots(rel.lhs - rel.rhs)), 0)


def reduces_to_zero(expr: sp.Expr) -> sp.Expr:
    """``expr`` reduced with each square root a symbol R bound by R^2 = radicand: 0 exactly
    when that suffices to show ``expr`` vanishes identically (else the reduced remainder).

    Examples
    --------
    >>> x, y = sp.symbols("x y", real=True)
    >>> r = sp.sqrt(x**2 + y**2)
    >>> reduces_to_zero(x / r**3 - x * (x**2 + y**2) ** sp.Rational(-3, 2))
    0
    >>> reduces_to_zero(r**2 - x**2)
    y**2
    """
    expr = _canonical_roots(sp.sympify(expr))
    radicands: dict[sp.Expr, sp.Symbol] = {}

    def root_symbol(base):
        if base not in radicands:
            radicands[base] = sp.Dummy(f"R{len(radicands)}", positive=True)
        return radicands[base]

    replaced = expr.replace(lambda e: e.is_Pow and e.exp.is_Rational and e.exp.q == 2,
                            lambda e: root_symbol(e.base) ** e.exp.p)
    num, _ = sp.fraction(sp.together(replaced))
    num = sp.expand(num)
    for base, sym in radicands.items():
        num = sp.expand(sp.rem(num, sym ** 2 - base, sym))
    if num == 0:
        return sp.Integer(0)
    back = {sym: sp.sqrt(base) for base, sym in radicands.items()}
    return num.xreplace(back)


def _split(expr: sp.Expr) -> tuple[list[tuple[sp.Basic, sp.Expr]], list[str]]:
    """Addends of ``expr`` as ``(condition, value while it holds)``; plain addends get
    ``sp.true``.  Anything else is returned as unsupported."""
    out, bad = [], []
    for term in sp.Add.make_args(sp.expand(expr, deep=False, mul=False, multinomial=False,
                                           power_exp=False, power_base=False, log=False)):
        folded = sp.piecewise_fold(term) if term.has(sp.Piecewise) else term
        if not folded.has(sp.Piecewise):
            out.append((sp.true, folded))
            continue
        args = folded.args if isinstance(folded, sp.Piecewise) else ()
        if (len(args) == 2 and args[1].cond is sp.true and args[1].expr == 0
                and not args[0].expr.has(sp.Piecewise)):
            out.append((args[0].cond, args[0].expr))
        else:
            bad.append(str(term)[:120])
    return out, bad


def command_is_minus_gradient(command: SimulatorCommand, joint: sp.Expr) -> CommandIdentity:
    """Prove ``command_i = -dJ/dq_i`` for every robot i, branch by branch.

    Parameters
    ----------
    command
        The simulator's command (:func:`simulator_command`).
    joint
        A joint potential J in ``command.positions`` (and ``command.goals``), e.g.
        ``JointPotentialModel.expr``: attraction and static terms of every robot plus one term
        per unordered pair.

    Returns
    -------
    CommandIdentity
        One :class:`BranchCheck` per robot and switching condition.  It holds when every
        group's difference reduces to 0 identically (for every position and goal).

    Examples
    --------
    >>> from apfcheck.scenario import load_scenario
    >>> from apfcheck.potential import JointPotentialModel
    >>> s = load_scenario("paper")
    >>> jm = JointPotentialModel.from_scenario(s, n_robots=2)
    >>> command_is_minus_gradient(simulator_command(s, n_robots=2), jm.expr).holds
    True
    >>> twice = jm.expr + sp.Add(*jm.pair_terms)   # every pair counted twice
    >>> ident = command_is_minus_gradient(simulator_command(s, n_robots=2), twice)
    >>> ident.holds, ident.failures[0].sources, ident.failures[0].ratio
    (False, ('robot 2',), '2')
    """
    branches, unsupported = [], []
    for i in range(command.n_robots):
        groups: dict[sp.Basic, dict] = {}

        def group(cond, groups=groups):
            key = _condition_key(cond)
            return groups.setdefault(key, {"cond": cond, "sources": [], "cmd": [[], []],
                                           "grad": [[], []]})

        for term in command.terms[i]:
            entry = group(term.condition)
            entry["sources"].append(term.source)
            for axis in (0, 1):
                entry["cmd"][axis].append(-term.value[axis])
        for axis in (0, 1):
            minus_grad = -sp.diff(joint, command.positions[2 * i + axis])
            parts, bad = _split(minus_grad)
            unsupported += [f"robot {i + 1}: {b}" for b in bad]
            for cond, value in parts:
                group(cond)["grad"][axis].append(value)
        for entry in groups.values():
            cmd = [sp.Add(*entry["cmd"][a]) for a in (0, 1)]
            grad = [sp.Add(*entry["grad"][a]) for a in (0, 1)]
            diffs = [reduces_to_zero(cmd[a] - grad[a]) for a in (0, 1)]
            ratio = None
            if any(d != 0 for d in diffs):
                ratio = _ratio(cmd, grad)
            branches.append(BranchCheck(i, str(entry["cond"]), tuple(entry["sources"]),
                                        (str(diffs[0]), str(diffs[1])), ratio))
    return CommandIdentity(tuple(branches), tuple(unsupported))


def _ratio(cmd: list[sp.Expr], grad: list[sp.Expr]) -> str | None:
    """``grad / cmd`` on a failing group when it is one constant (c * cmd - grad reduces to
    0), read off the first component that is not 0."""
    for c, g in zip(cmd, grad, strict=True):
        if c == 0:
            continue
        if g == 0:
            return "0"
        guess = sp.nsimplify(sp.simplify(g / c))
        if guess.is_number and reduces_to_zero(guess * c - g) == 0:
            return str(guess)
        return None
    return None

