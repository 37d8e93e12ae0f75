"""Validation of the potential-family keys of ``[potential]`` and of ``[[lyapunov]]`` tables.

This module owns the keys that choose a potential family (``attractive``, ``repulsive`` and
their parameters) and the Lyapunov candidate tables; :mod:`apfcheck.scenario.io` owns the rest
of the file and calls in here. Expressions are checked with the restricted grammar of
:mod:`apfcheck.expr` at load time, so a bad formula is an invalid scenario, never a later crash.
Once the geometry is known, :func:`check_expression_domains` samples every formula on the free
space and refuses one that is not real and finite there.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace
from typing import TYPE_CHECKING, Any

from apfcheck.errors import InvalidScenario
from apfcheck.scenario.convert import as_float
from apfcheck.scenario.convert import show as _show

if TYPE_CHECKING:
    import sympy as sp
from apfcheck.scenario.model import (
    ATTRACTIVE_FAMILIES,
    LYAPUNOV_DYNAMICS,
    REPULSIVE_FAMILIES,
    Lyapunov,
    Potential,
)

__all__ = ["FAMILY_KEYS", "LYAPUNOV_KEYS", "check_expression_domains",
           "lyapunov_variables", "parse_family", "parse_lyapunov"]

# Which family uses which parameter (a parameter given for another family is an error).
FAMILY_KEYS = {"switch_distance": ("attractive", ("quadratic-conic",)),
               "n": ("repulsive", ("ge-cui",)),
               "gain": ("repulsive", ("exponential",)),
               "length": ("repulsive", ("exponential",)),
               "kappa": ("repulsive", ("navigation-function",)),
               "expression": ("repulsive", ("expression",))}
_REQUIRED = {"quadratic-conic": ("switch_distance",), "exponential": ("gain", "length"),
             "navigation-function": ("kappa",), "expression": ("expression",)}
LYAPUNOV_KEYS = ("id", "expression", "dynamics", "region", "goal")
_MAX_LYAPUNOV = 32


def _positive(value: Any, key: str) -> float:
    out = as_float(value, key)
    if not math.isfinite(out) or out <= 0:
        raise InvalidScenario(key, f"expected a finite number > 0, got {_show(value)}")
    return out


def lyapunov_variables(dynamics: str) -> dict[str, sp.Symbol]:
    """The names a Lyapunov expression may use for ``dynamics`` and their SymPy symbols.

    Examples
    --------
    >>> sorted(lyapunov_variables("unicycle"))
    ['U', 'gx', 'gy', 'theta', 'x', 'y']
    """
    names = ["x", "y", "gx", "gy", "U"] + (["theta"] if dynamics == "unicycle" else [])
    import sympy as sp

    return {n: sp.Symbol(n, real=True) for n in names}


def parse_family(raw: Mapping[str, Any], base: Potential) -> Potential:
    """Read the family keys of a ``[potential]`` table onto ``base``.

    Raises
    ------
    InvalidScenario
        For an unknown family, a parameter of another family, a missing or out-of-range
        parameter, or an expression outside the grammar.
    """
    def choice(name: str, options: tuple[str, ...], default: str) -> str:
        value = raw.get(name, default)
        if not isinstance(value, str) or value not in options:
            raise InvalidScenario(f"potential.{name}", "expected one of "
                                  f"{', '.join(repr(o) for o in options)}, got {_show(value)}")
        return value

    families = {"attractive": choice("attractive", ATTRACTIVE_FAMILIES, "quadratic"),
                "repulsive": choice("repulsive", REPULSIVE_FAMILIES, "khatib")}
    values: dict[str, Any] = {}
    for name, (which, owners) in FAMILY_KEYS.items():
        if name not in raw:
            continue
        if families[which] not in owners:
            raise InvalidScenario(f"potential.{name}", f"only used with {which} = "
                                  f"{' or '.join(repr(o) for o in owners)} (here {which} = "
                                  f"{families[which]!r}), got {_show(raw[name])}")
        if name == "expression":
            text = raw[name]
            from apfcheck.expr import parse_expression
            from apfcheck.potential.families import expression_symbols

            parse_expression(text, key="potential.expression", variables=expression_symbols())
            values[name] = text
        else:
            values[name] = _positive(raw[name], f"potential.{name}")
            if name == "kappa" and (not values[name].is_integer() or values[name] > 1000):
                raise InvalidScenario("potential.kappa", "expected an integer in [1, 1000] "
                                      f"(Rimon-Koditschek's exponent), got {_show(raw[name])}")
            if name == "n" and values[name] > 64:
                raise InvalidScenario("potential.n", f"expected a number in (0, 64], got "
                                                     f"{_show(raw[name])}")
    for family in families.values():
        for name in _REQUIRED.get(family, ()):
            if name not in values:
                raise InvalidScenario(f"potential.{name}", f"missing: required when "
                                      f"{FAMILY_KEYS[name][0]} = {family!r}")
    return replace(base, **families, **values)


def _finite_numbers(value: Any, key: str, length: int, form: str) -> tuple[float, ...]:
    """An array of ``length`` finite numbers, ``form`` (``"[x, y]"``) in its error message."""
    if not isinstance(value, list) or len(value) != length:
        raise InvalidScenario(key, f"expected {form}, got {_show(value)}")
    out = []
    for i, v in enumerate(value):
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            raise InvalidScenario(f"{key}[{i}]", f"expected a finite number, got {_show(v)}")
        out.append(float(v))
    return tuple(out)


def _box(value: Any, key: str) -> tuple[float, float, float, float]:
    out = _finite_numbers(value, key, 4, "[xmin, xmax, ymin, ymax]")
    if not (out[0] < out[1] and out[2] < out[3]):
        raise InvalidScenario(key, f"expected xmin < xmax and ymin < ymax, got {_show(value)}")
    return out


def _point(value: Any, key: str) -> tuple[float, float]:
    return _finite_numbers(value, key, 2, "[x, y]")


def parse_lyapunov(raw: Any) -> tuple[Lyapunov, ...]:
    """Read the ``[[lyapunov]]`` array of tables.

    Examples
    --------
    >>> parse_lyapunov([{"id": "V", "expression": "(x - gx)^2 + (y - gy)^2"}])[0].dynamics
    'single-integrator'
    """
    if not isinstance(raw, list):
        raise InvalidScenario("lyapunov", f"expected an array of tables ([[lyapunov]]), got "
                                          f"{_show(raw)}")
    if len(raw) > _MAX_LYAPUNOV:
        raise InvalidScenario("lyapunov", f"at most {_MAX_LYAPUNOV} candidates, got {len(raw)}")
    out: list[Lyapunov] = []
    seen: set[str] = set()
    for i, item in enumerate(raw):
        path = f"lyapunov[{i}]"
        if not isinstance(item, Mapping):
            raise InvalidScenario(path, f"expected a table, got {_show(item)}")
        unknown = [k for k in item if k not in LYAPUNOV_KEYS]
        if unknown:
            name = str(unknown[0])
            name = name if name.isprintable() and name.strip() == name else repr(name)
            raise InvalidScenario(f"{path}.{name}",
                                  f"unknown key (allowed here: {', '.join(LYAPUNOV_KEYS)})")
        for req in ("id", "expression"):
            if req not in item:
                raise InvalidScenario(f"{path}.{req}", "missing required key")
        ident = item["id"]
        if (not isinstance(ident, str) or not ident or len(ident) > 64
                or not all(c.isalnum() or c in "-_." for c in ident)):
            raise InvalidScenario(f"{path}.id", "expected 1-64 letters, digits, '-', '_' or "
                                                f"'.', got {_show(ident)}")
        if ident in seen:
            raise InvalidScenario(f"{path}.id", f"duplicate id {ident!r}")
        seen.add(ident)
        dynamics = item.get("dynamics", "single-integrator")
        if not isinstance(dynamics, str) or dynamics not in LYAPUNOV_DYNAMICS:
            raise InvalidScenario(f"{path}.dynamics", "expected one of "
                                  f"{', '.join(repr(o) for o in LYAPUNOV_DYNAMICS)}, got "
                                  f"{_show(dynamics)}")
        from apfcheck.expr import parse_expression

        parse_expression(item["expression"], key=f"{path}.expression",
                         variables=lyapunov_variables(dynamics))
        region = _box(item["region"], f"{path}.region") if "region" in item else None
        goal = _point(item["goal"], f"{path}.goal") if "goal" in item else None
        out.append(Lyapunov(ident, item["expression"], dynamics, region, goal))
    return tuple(out)


def dump_family(doc: dict[str, Any]) -> dict[str, Any]:
    """Drop the family keys that hold their defaults, so the presets dump unchanged."""
    if doc.get("attractive") == "quadratic":
        del doc["attractive"]
    if doc.get("repulsive") == "khatib":
        del doc["repulsive"]
    return doc


def dump_lyapunov(items: tuple[Lyapunov, ...]) -> list[dict[str, Any]]:
    """``[[lyapunov]]`` tables for the dump (optional keys only when set)."""
    out = []
    for v in items:
        table: dict[str, Any] = {"id": v.id, "expression": v.expression, "dynamics": v.dynamics}
        if v.region is not None:
            table["region"] = list(v.region)
        if v.goal is not None:
            table["goal"] = list(v.goal)
        out.append(table)
    return out


#: Samples per decade-spanning axis of the domain check (see check_expression_domains).
_RHO_SAMPLES = 48
_D_GOAL_SAMPLES = 16
_GRID = 17
_HEADINGS = 8


def _diagonal(scenario) -> float:
    xmin, xmax, ymin, ymax = scenario.arena.bounds
    return math.hypot(xmax - xmin, ymax - ymin)


def _potential_samples(scenario) -> tuple[dict[str, Any], str]:
    """(rho, d_goal, rho0, k_rep) samples of the free space, and the domain in words.

    rho is a distance to a repeller (minus body radii in surface mode) and d_goal a distance
    to a goal; both lie within the arena's diagonal D. rho runs over (0, D], log-spaced from
    D/1000 so poles at 0 are approached but not met, plus each influence radius and points a
    hair either side of it; d_goal over 0 and the same spacing.
    """
    import numpy as np

    pot = scenario.potential
    diag = _diagonal(scenario)
    rho0s = sorted({pot.rho0, *(pot.fire_rho0 if pot.fires_repel else ())})
    near = [r * f for r in rho0s for f in (1 - 1e-6, 1.0, 1 + 1e-6) if 0 < r * f <= diag]
    rho = np.unique(np.concatenate([np.geomspace(diag * 1e-3, diag, _RHO_SAMPLES), near]))
    d_goal = np.concatenate([[0.0], np.geomspace(diag * 1e-3, diag, _D_GOAL_SAMPLES)])
    r, d, r0 = (a.ravel() for a in np.meshgrid(rho, d_goal, rho0s, indexing="ij"))
    values = {"rho": r, "d_goal": d, "rho0": r0, "k_rep": np.full(r.shape, pot.k_rep)}
    shown = ", ".join(f"{v:g}" for v in rho0s)
    domain = (f"rho in (0, {diag:.4g}] and d_goal in [0, {diag:.4g}] (the arena's diagonal), "
              f"rho0 = {shown}, k_rep = {pot.k_rep:g}; {r.size} samples")
    return values, domain


def _free_points(scenario, region) -> tuple[Any, Any]:
    """A grid over ``region`` without the points inside a tree body (plus the robot's radius),
    the free space :func:`apfcheck.equilibria.lyapunov.check_lyapunov` certifies on."""
    import numpy as np

    xmin, xmax, ymin, ymax = region
    x, y = (a.ravel() for a in np.meshgrid(np.linspace(xmin, xmax, _GRID),
                                           np.linspace(ymin, ymax, _GRID), indexing="ij"))
    free = np.ones(x.shape, dtype=bool)
    for t in scenario.trees:
        free &= np.hypot(x - t.center[0], y - t.center[1]) > t.radius + scenario.robots.radius
    return x[free], y[free]


def _potential_function(scenario):
    """``(x, y, gx, gy) -> U`` on arrays, from the SymPy formulas of :mod:`apfcheck.potential`:
    the attraction (or the navigation function) and one generic repeller term summed over the
    static repellers, so the cost does not grow with their number."""
    import sympy as sp

    from apfcheck.potential.compile import NUMPY_MODULES
    from apfcheck.potential.families import Family, repulsive_family_term
    from apfcheck.potential.symbolic import (
        PotentialModel,
        exact,
        repulsive_term,
        static_repellers,
    )

    pot = scenario.potential
    family = Family.from_scenario(scenario)
    model = PotentialModel(exact(pot.k_att), exact(pot.k_rep), (), family)
    syms = model.symbols
    base = sp.lambdify(list(syms), model.expr, modules=NUMPY_MODULES)
    if family.replaces_sum:
        return base
    x, y = syms[:2]
    cx, cy, off, r0 = sp.symbols("cx cy off r0", real=True)
    rho = sp.sqrt((x - cx) ** 2 + (y - cy) ** 2) - off
    if family.repulsive == "khatib":
        term = repulsive_term(rho, k_rep=model.k_rep, rho0=r0)
    else:
        term = repulsive_family_term(family, rho, k_rep=model.k_rep, rho0=r0,
                                     d_goal=model.goal_distance)
    one = sp.lambdify([*syms, cx, cy, off, r0], term, modules=NUMPY_MODULES)
    reps = [(r.center[0], r.center[1], r.offset, r.rho0) for r in static_repellers(scenario)]

    def value(*args):
        total = base(*args)
        for rep in reps:
            total = total + one(*args, *rep)
        return total

    return value


def check_expression_domains(scenario) -> None:
    """Refuse a formula of ``scenario`` that is not real and finite on its free space.

    ``potential.expression`` is sampled by :func:`_potential_samples`; each
    ``lyapunov[i].expression`` on a grid over its region (default the arena) without the tree
    bodies, and at the equilibrium (control point at its goal), every heading for the
    unicycle, with ``U`` the potential at the control point (points where U itself is not
    finite, the poles of the potential, are left out). This is a deterministic sampling
    check with bounded work, not a proof: it catches ``sqrt(rho - 1)``, ``log(rho - 0.5)``,
    ``exp(1/rho^2)`` overflowing near a repeller or a candidate ``log(U)`` at the goal,
    before any command starts.

    Raises
    ------
    InvalidScenario
        Naming the key, the first failing sample and the sampled domain.

    Examples
    --------
    >>> from dataclasses import replace
    >>> from apfcheck.potential._examples import family_scenario
    >>> s = family_scenario("expression")
    >>> check_expression_domains(s)
    >>> check_expression_domains(replace(s, potential=replace(
    ...     s.potential, expression="sqrt(rho - 1)")))  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    apfcheck.errors.InvalidScenario: potential.expression: not real at rho=0.00282843 (got nan): ...
    """
    pot = scenario.potential
    if pot.repulsive == "expression":
        from apfcheck.expr import check_real, parse_expression
        from apfcheck.potential.families import expression_symbols

        parsed = parse_expression(pot.expression, key="potential.expression",
                                  variables=expression_symbols())
        values, domain = _potential_samples(scenario)
        check_real(parsed, values, key="potential.expression", domain=domain)
    if scenario.lyapunov:
        _check_lyapunov_domains(scenario)


def _check_lyapunov_domains(scenario) -> None:
    import numpy as np

    from apfcheck.expr import check_real, parse_expression

    u_of = None
    for i, table in enumerate(scenario.lyapunov):
        key = f"lyapunov[{i}].expression"
        parsed = parse_expression(table.expression, key=key,
                                  variables=lyapunov_variables(table.dynamics))
        region = table.region if table.region is not None else scenario.arena.bounds
        goal = table.goal if table.goal is not None else scenario.dock.center
        gx, gy = float(goal[0]), float(goal[1])
        ell = scenario.robots.projection_distance if table.dynamics == "unicycle" else 0.0
        x, y = _free_points(scenario, region)
        heads = (np.linspace(-math.pi, math.pi, _HEADINGS, endpoint=False)
                 if table.dynamics == "unicycle" else np.zeros(1))
        x, y, theta = (np.repeat(x, len(heads)), np.repeat(y, len(heads)),
                       np.tile(heads, len(x)))
        # The equilibrium states too (control point at the goal), where V must be finite.
        x = np.concatenate([x, gx - ell * np.cos(heads)])
        y = np.concatenate([y, gy - ell * np.sin(heads)])
        theta = np.concatenate([theta, heads])
        values = {"x": x, "y": y, "theta": theta, "gx": np.full(x.shape, gx),
                  "gy": np.full(x.shape, gy)}
        if "U" in parsed.variables:
            u_of = u_of or _potential_function(scenario)
            with np.errstate(all="ignore"):
                u = np.broadcast_to(np.asarray(
                    u_of(x + ell * np.cos(theta), y + ell * np.sin(theta),
                         values["gx"], values["gy"]), dtype=float), x.shape)
            keep = np.isfinite(u)
            values = {k: v[keep] for k, v in values.items()} | {"U": u[keep]}
        xmin, xmax, ymin, ymax = region
        domain = (f"the free part of [{xmin:g}, {xmax:g}] x [{ymin:g}, {ymax:g}] and the "
                  f"goal ({gx:g}, {gy:g}); {values['x'].size} samples")
        check_real(parsed, values, key=key, domain=domain)
