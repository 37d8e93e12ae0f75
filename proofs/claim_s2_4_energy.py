"""Section 2.4 and 1.2: the energy model and its Lyapunov argument."""

from __future__ import annotations

from fractions import Fraction

import sympy as sp

from apfcheck.claims import Corrected, RecheckResult, Verdict, Witness, claim
from apfcheck.potential import exact


def _energy_symbols():
    e0, e_ref, d, t = sp.symbols("E0 E_ref d t", positive=True)
    energy = e0 - d * t                       # eq. (26)
    v = (energy - e_ref) ** 2 / 2             # eq. (28)
    return e0, e_ref, d, t, energy, v


@claim(
    id="energy.lyapunov",
    source="§2.4.2 eq. (26)-(28)",
    statement=("With V(E) = (E - E_ref)^2 / 2 and dE/dt = -battery_decay_rate, dV/dt < 0 for "
               "E > E_ref, so the energy E(t) tends asymptotically to E_ref."),
)
def check_energy_lyapunov(ctx):
    scenario = ctx.scenario
    e0, e_ref, d, t, energy, v = _energy_symbols()
    vdot = sp.diff(v, t)
    paper_vdot = -(energy - e_ref) * d
    derivative_ok = sp.expand(vdot - paper_vdot) == 0
    crossing = sp.solve(sp.Eq(energy, e_ref), t)
    limit = sp.limit(energy, t, sp.oo)
    evidence = {
        "dV_dt": str(sp.factor(vdot)),
        "paper_dV_dt_matches": derivative_ok,
        "E_reaches_E_ref_at": [str(c) for c in crossing],
        "lim_E_t_to_infinity": str(limit),
        "E_ref_assumption": ("E_ref is not given by the paper; the witness takes the scenario's "
                             "energy.reference (by default the low-battery threshold, the level "
                             "the robot is meant to return at)"),
    }
    # Concrete numbers: the preset's lowest starting battery and its own decay per step.
    level = exact(min(scenario.robots.battery))
    ref = exact(scenario.energy_reference)
    rate = exact(scenario.energy.decay_per_step)
    if rate == 0:
        return Verdict.proved("no decay: E stays at E(0); the claim's premise dE/dt < 0 is void",
                              evidence=evidence)
    if level <= ref:
        ref = level / 2
    t_star = (level - ref) / rate
    t_w = 2 * t_star
    subs = {e0: level, e_ref: ref, d: rate, t: t_w}
    variables = {
        "E0": str(level), "E_ref": str(ref), "decay_per_step": str(rate),
        "t_reach_E_ref": str(t_star), "t": str(t_w),
        "E_t": str(energy.subs(subs)), "V_0": str(v.subs(subs | {t: 0})),
        "V_t": str(v.subs(subs)), "dV_dt_at_t": str(vdot.subs(subs)),
    }

    def recheck(w: Witness) -> RecheckResult:
        x = {k: Fraction(val) for k, val in w.data["variables"].items()}
        e_t = x["E0"] - x["decay_per_step"] * x["t"]
        v_0 = (x["E0"] - x["E_ref"]) ** 2 / 2
        v_t = (e_t - x["E_ref"]) ** 2 / 2
        vdot_t = -(e_t - x["E_ref"]) * x["decay_per_step"]
        ok = (e_t < x["E_ref"] and vdot_t > 0 and v_t >= v_0
              and x["E0"] - x["decay_per_step"] * x["t_reach_E_ref"] == x["E_ref"])
        return RecheckResult(ok, "exact fractions from eq. (26) and (28)",
                             f"E(t) = {e_t}, V(t) = {v_t} >= V(0) = {v_0}, dV/dt = {vdot_t} > 0")

    witness = Witness("state", {"variables": variables}, recheck=recheck)
    corrected_ok = (derivative_ok and len(crossing) == 1
                    and sp.simplify(crossing[0] - (e0 - e_ref) / d) == 0
                    and sp.simplify(vdot.subs(t, crossing[0])) == 0
                    and sp.simplify(sp.diff(vdot, t) - d**2) == 0)
    corrected = _when_v_stops_decreasing(scenario, crossing[0], (e0, e_ref, d),
                                         corrected_ok)
    return Verdict.refuted(
        f"E(t) = E(0) - decay t is linear: it reaches E_ref = {float(ref):g} at t = "
        f"{float(t_star):g} steps and passes it; at t = {float(t_w):g}, V is back to V(0) with "
        f"dV/dt = {float(vdot.subs(subs)):g} > 0, and lim E(t) = -infinity",
        witness, evidence=evidence, corrected=corrected)


def _when_v_stops_decreasing(scenario, t_star, symbols, derivation_ok: bool) -> Corrected:
    """Where V of eq. (28) stops being a Lyapunov function for this scenario's robots: each
    robot's own crossing time t* = (E(0) - E_ref)/decay, in exact arithmetic, against the
    run's horizon.  (The algebra alone holds for every scenario; the crossings are this
    scenario's.)"""
    e0, e_ref, d = symbols
    ref = exact(scenario.energy_reference)
    rate = exact(scenario.energy.decay_per_step)
    horizon = scenario.sim.steps
    crossings = [sp.nsimplify(t_star.subs({e0: exact(level), e_ref: ref, d: rate}))
                 for level in scenario.robots.battery]
    inside = [i + 1 for i, c in enumerate(crossings) if 0 < c <= horizon]
    above = [i + 1 for i, c in enumerate(crossings) if c <= 0]
    shown = [float(c) for c in crossings]
    when = (f"within the horizon sim.steps = {horizon} for robots {inside}" if inside else
            f"after the horizon sim.steps = {horizon} for every robot, so within the run V "
            "does decrease")
    statement = (
        "Without recharging, E falls through E_ref at t* = (E(0) - E_ref)/decay and keeps "
        "falling; dV/dt = decay^2 (t - t*) changes sign there, so V is a Lyapunov function only "
        "on {E >= E_ref} and E(t) -> -infinity, not E_ref. On this scenario (E_ref = "
        f"{float(ref):g}, decay {float(rate):g} per step) t* = "
        f"{', '.join(f'{x:g}' for x in shown)} steps for robots 1 to {len(shown)}: V stops "
        f"decreasing {when}"
        + (f"; robots {above} start at or below E_ref, where dV/dt > 0 from the first step"
           if above else "") + ".")
    if not derivation_ok:
        return Corrected(statement, Verdict.inconclusive("symbolic derivation did not reduce",
                                                         reason="unexpected form"))
    return Corrected(statement, Verdict.proved(
        f"symbolic: the unique root of E(t) = E_ref is t* = {t_star}, dV/dt vanishes there and "
        f"d^2V/dt^2 = decay^2 > 0; exact t* per robot {[str(c) for c in crossings]} against "
        f"sim.steps = {horizon}",
        evidence={"t_star": str(t_star), "t_star_per_robot": [str(c) for c in crossings],
                  "horizon_steps": horizon, "crossing_within_run": inside}))


@claim(
    id="energy.model-consistency",
    source="§1.2 against §2.4 eq. (26)",
    statement=("The energy model consumes more energy when travelling long distances, near "
               "obstacles, or extinguishing fires (§1.2); eq. (26), E(t) = E(0) - "
               "battery_decay_rate t, is that model."),
)
def check_energy_model(ctx):
    # Decided from the structure of eq. (26) as written, whatever costs a scenario configures:
    # E is a function of E(0), the decay rate and t only.
    t, path, near, ext = sp.symbols("t L T_obs T_ext", nonnegative=True)
    e0, rate = sp.symbols("E0 battery_decay_rate", positive=True)
    eq26 = e0 - rate * t
    activity = {"distance": path, "obstacle proximity": near, "extinguishing": ext}
    partials = {k: sp.diff(eq26, v) for k, v in activity.items()}
    evidence = {"eq26": str(eq26), "free_symbols": sorted(str(v) for v in eq26.free_symbols),
                "partial_derivatives": {k: str(v) for k, v in partials.items()},
                "scenario_costs_ignored": ("the scenario's distance/obstacle/extinguish costs "
                                           "configure apfcheck's simulator, not eq. (26)")}
    flat = [k for k, v in partials.items() if v == 0]
    if not flat:
        return Verdict.proved("eq. (26) depends on distance, obstacle proximity and "
                              "extinguishing", evidence=evidence)
    decay = exact(ctx.scenario.energy.decay_per_step)
    idle = {"t": 1000, "L": 0, "T_obs": 0, "T_ext": 0}
    busy = {"t": 1000, "L": 10, "T_obs": 500, "T_ext": 500}
    data = {"variables": {"E0": 100, "battery_decay_rate": str(decay), "idle_robot": idle,
                          "busy_robot": busy,
                          "E_idle": str(eq26.subs({e0: 100, rate: decay, t: 1000})),
                          "E_busy": str(eq26.subs({e0: 100, rate: decay, t: 1000}))},
            "flat_in": flat, "eq26_terms": {"E0": "1", "t": "-battery_decay_rate",
                                            "L": "0", "T_obs": "0", "T_ext": "0"}}

    def recheck(w: Witness) -> RecheckResult:
        # Eq. (26) re-written with fractions: E = E0 - rate * t; §1.2 demands that more
        # travel, obstacle time or extinguishing lowers E at equal t.
        v = w.data["variables"]
        r = Fraction(v["battery_decay_rate"])

        def energy(robot):
            return Fraction(v["E0"]) - r * robot["t"]

        same_time = v["idle_robot"]["t"] == v["busy_robot"]["t"]
        busier = all(v["busy_robot"][k] > v["idle_robot"][k] for k in ("L", "T_obs", "T_ext"))
        e_i, e_b = energy(v["idle_robot"]), energy(v["busy_robot"])
        stored = Fraction(v["E_idle"]) == e_i and Fraction(v["E_busy"]) == e_b
        ok = same_time and busier and stored and e_b == e_i
        return RecheckResult(ok, "eq. (26) re-evaluated in exact fractions",
                             f"E idle = {e_i}, E busy = {e_b} (busier in L, T_obs, T_ext: "
                             f"{busier}; same t: {same_time}; stored values match: {stored})")

    # No corrected statement: "E(0) - decay t - c_L L - c_obs T_obs - c_ext T_ext is consistent
    # with §1.2" is true by the way that model is written (dE/dL = -c_L), for every scenario.
    # What §1.2's costs do to the runs is the paper preset's energy-costs reading instead.
    evidence["corrected_omitted"] = ("the only correction, eq. (26) plus positive activity "
                                     "costs, has them by the way it is written, for every "
                                     "scenario")
    evidence["model_section_1_2_asks_for"] = (
        "E(t) = E(0) - decay t - c_L L(t) - c_obs T_obs(t) - c_ext T_ext(t) with positive costs; "
        "apfcheck's simulator runs it (energy.distance_cost, energy.obstacle_cost, "
        "energy.extinguish_cost), and the paper preset's energy-costs reading re-runs every "
        "simulated claim with it")
    return Verdict.refuted(
        f"eq. (26) has no term for {', '.join(flat)} (its only variables are "
        f"{', '.join(evidence['free_symbols'])}): a robot that travels, works near trees and "
        "extinguishes for 1000 steps ends with the same energy as an idle one "
        f"({float(decay * 1000):g} used by both)",
        Witness("state", data, recheck=recheck), evidence=evidence)
