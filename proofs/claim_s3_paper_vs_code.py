"""The paper's text against its published script, row by row: what the text says (with its
section) next to what the script does.

The text side is what the paper itself states, never an apfcheck assumption: where the text
says nothing the row reads "text silent" and is not counted as agreement or difference (values
apfcheck had to take from the script, such as the fire positions, are not "shared").  The code
side is read from the ``paper-code`` scenario; every compared value is computed, not listed.
"""

from __future__ import annotations

import tomllib
from importlib import resources

from apfcheck.claims import Corrected, RecheckResult, Verdict, Witness, claim
from apfcheck.potential import static_repellers

SILENT = "text silent"
#: The text says something that fits more than one model (counted like "text silent").
AMBIGUOUS = "text ambiguous"


def _repels(s) -> list[str]:
    kinds = sorted({r.kind for r in static_repellers(s)})
    return sorted({*kinds, *(["robot"] if s.potential.robots_repel else [])})


def _code_step(s) -> float:
    return round(s.robots.max_speed * s.sim.dt, 12)


# (aspect, text section, text value or None when the text is silent, code reader, raw keys)
_ROWS = (
    ("number of robots", "§1.5", 5, lambda s: s.robots.count, ("robots.count",)),
    ("iterations", "§1.4, §1.5 (3000 time steps)", 3000, lambda s: s.sim.steps,
     ("sim.steps",)),
    ("stops early once every fire is out", "§1.4 (runs for 3000 iterations)", False,
     lambda s: s.sim.stop_when_fires_out, ("sim.stop_when_fires_out",)),
    ("number of trees", "§1.1 (two circles representing unburnt trees)", 2,
     lambda s: len(s.trees), ("trees",)),
    ("tree positions", "§1.2 (random with a fixed seed; no values)", None,
     lambda s: [list(t.center) for t in s.trees], ("trees",)),
    ("tree radius", "§1.1-1.2 (proportional to real trees; no value)", None,
     lambda s: sorted({t.radius for t in s.trees}), ("trees",)),
    ("number of fires", "§1.1 (three burning trees)", 3, lambda s: len(s.fires), ("fires",)),
    ("fire positions", "§1.1 (pre-determined; no values)", None,
     lambda s: [list(f.center) for f in s.fires], ("fires",)),
    ("fire radius", "§1.4, §1.5", 0.21, lambda s: sorted({f.radius for f in s.fires})[0]
     if len({f.radius for f in s.fires}) == 1 else [f.radius for f in s.fires], ("fires",)),
    ("fire reduction per robot per step", "§1.5", 0.001, lambda s: s.fire.reduction_rate,
     ("fire.reduction_rate",)),
    ("fire threshold", "§1.5", 0.01, lambda s: s.fire.threshold, ("fire.threshold",)),
    ("extinguishing pauses while any robot is low", "§1.4-1.7 (no such rule)", None,
     lambda s: s.fire.pause_when_any_low, ("fire.pause_when_any_low",)),
    ("which fires burn down", "§1.4 (intensity decreases when robots are within the fire "
     "radius)", "every", lambda s: s.fire.burn, ("fire.burn",)),
    ("fire zones and dock tested on the control points", "§1.4-1.7 (no such rule)", None,
     lambda s: s.sim.zone_test, ("sim.zone_test",)),
    ("recharge before or after the fire update (and its freeze)", "§1.4-1.7 (no such rule)",
     None, lambda s: s.energy.recharge_order, ("energy.recharge_order",)),
    ("k_att", "§1.5", 1.0, lambda s: s.potential.k_att, ("potential.k_att",)),
    ("k_rep", "§1.5", 0.3, lambda s: s.potential.k_rep, ("potential.k_rep",)),
    ("sensing radius rho0", "§1.5", 0.2, lambda s: s.potential.rho0, ("potential.rho0",)),
    ("what repels", "§1.3 (obstacles, i.e. unburnt trees, and other robots)",
     ["robot", "tree"], _repels,
     ("potential.robots_repel", "potential.fires_repel", "potential.fire_rho0")),
    ("max displacement per iteration", "§1.5 (0.1 units per time step)", 0.1, _code_step,
     ("robots.max_speed", "sim.dt")),
    ("time step length", "§1.5 (time steps; no duration)", None, lambda s: s.sim.dt,
     ("sim.dt",)),
    ("dynamics", "§1.4 (single integrators with unicycle dynamics)", AMBIGUOUS,
     lambda s: s.robots.dynamics, ("robots.dynamics",)),
    ("start-up phase to random targets", "§1.1 (random starting positions; no start-up "
     "phase)", 0, lambda s: s.sim.startup_steps, ("sim.startup_steps",)),
    ("task allocation", "§1.8, §2.4.1 (by distance to fires and energy levels)",
     "distance and energy", lambda s: "distance and energy"
     if s.sim.allocation in ("nearest", "nearest-energy") else s.sim.allocation,
     ("sim.allocation",)),
    ("initial batteries", "§1.5", [95.0, 90.0, 95.0, 55.0, 85.0],
     lambda s: [float(b) for b in s.robots.battery], ("robots.battery",)),
    ("battery decay per step", "§1.5, eq. (26)", 0.025, lambda s: s.energy.decay_per_step,
     ("energy.decay_per_step",)),
    ("energy cost of distance, obstacles, extinguishing", "§1.2 (higher consumption for each)",
     "positive", lambda s: "positive" if (s.energy.distance_cost > 0 and s.energy.obstacle_cost
                                         > 0 and s.energy.extinguish_cost > 0) else "none",
     ("energy.distance_cost", "energy.obstacle_cost", "energy.extinguish_cost")),
    ("low-battery threshold", "§1.5", 25.0, lambda s: s.energy.low_threshold,
     ("energy.low_threshold",)),
    ("recharged to", "§1.7 (fully recharged)", 100.0, lambda s: s.energy.recharge_to,
     ("energy.recharge_to",)),
    ("charging station", "§1.5", [0.9, -0.9], lambda s: list(s.dock.center), ("dock",)),
    ("dock radius", "§1.5 (a point; no radius)", None, lambda s: s.dock.radius, ("dock",)),
    ("arena", "§1.4 ([-1, 1] in x and y)", [-1.0, 1.0, -1.0, 1.0],
     lambda s: list(s.arena.bounds), ("arena.bounds",)),
    ("safety filter in the simulation", "§2.6 describes CBFs; §3 does not say they ran", None,
     lambda s: s.sim.filter, ("sim.filter",)),
)


def _no_pair_repulsion(s) -> str | None:
    if s.potential.robots_repel:
        return None
    return ("the script's potential has no robot-robot term, so the premise of Theorem 2 "
            "(eq. 6-7: robots repel each other) fails on it and thm2.collision-avoidance does "
            "not apply there; the script keeps robots apart with its barrier certificate "
            f"(sim.filter = {s.sim.filter!r}) instead")


#: Consequences of a differing row for the paper's theorems: aspect -> note on the code side.
_NOTES = {"what repels": _no_pair_repulsion}
#: The same consequences in a few words, for the verdict's message (whatever rows it lists).
_CONSEQUENCES = {"what repels": "the script has no robot-robot repulsion, so Theorem 2's "
                                "premise fails in the script"}


def _same(a, b) -> bool:
    if isinstance(a, float | int) and isinstance(b, float | int):
        return abs(float(a) - float(b)) <= 1e-12 * max(1.0, abs(float(a)))
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return a == b


def _table(code) -> list[dict]:
    rows = []
    for aspect, section, text, read, keys in _ROWS:
        value = read(code)
        status = (SILENT if text is None else AMBIGUOUS if text == AMBIGUOUS
                  else "agree" if _same(text, value) else "differ")
        shown = SILENT if text is None else text
        # "paper" / "paper_code" are the columns the reports' paper-vs-code table shows.
        row = {"aspect": aspect, "text": shown, "text_source": section, "code": value,
               "status": status, "keys": list(keys), "paper": shown, "paper_code": value}
        note = _NOTES[aspect](code) if aspect in _NOTES and status == "differ" else None
        if note:
            row["note"] = note
        rows.append(row)
    return rows


@claim(
    id="paper-vs-code",
    source="§1.1-§1.8, §2.2, §3 against the published simulation script",
    statement="The published simulation script implements the model the text describes.",
    needs=("preset:paper-code",),
    kind="finding",
)
def check_paper_vs_code(ctx):
    code = ctx.scenario
    rows = _table(code)
    differ = [r for r in rows if r["status"] == "differ"]
    agree = [r for r in rows if r["status"] == "agree"]
    silent = [r for r in rows if r["status"] in (SILENT, AMBIGUOUS)]
    evidence = {"rows": rows, "counts": {"agree": len(agree), "differ": len(differ),
                                         "text silent or ambiguous": len(silent)},
                "note": "text silent rows are the script's own choices; they are neither "
                        "agreement nor difference",
                "premises_failing_in_code": [{"aspect": r["aspect"], "note": r["note"]}
                                             for r in rows if "note" in r]}
    if not differ:
        return Verdict.proved(f"every aspect the text fixes agrees ({len(agree)} rows; "
                              f"{len(silent)} rows where the text is silent)", evidence=evidence)

    def recheck(w: Witness) -> RecheckResult:
        # Re-read the script's preset as raw TOML (no dataclasses, no validation) and confirm
        # each differing row's code value there, then compare it with the text value again.
        path = resources.files("apfcheck.scenario").joinpath("presets/paper-code.toml")
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
        en, pot, sim = doc.get("energy", {}), doc.get("potential", {}), doc["sim"]
        raw = {"robots.count": lambda: doc["robots"]["count"],
               "sim.steps": lambda: sim["steps"],
               "sim.stop_when_fires_out": lambda: sim.get("stop_when_fires_out", False),
               "trees": lambda: len(doc.get("trees", [])),
               "fires": lambda: len(doc.get("fires", [])),
               "fire.reduction_rate": lambda: doc["fire"]["reduction_rate"],
               "fire.threshold": lambda: doc["fire"]["threshold"],
               "fire.burn": lambda: doc["fire"].get("burn", "every"),
               "potential.k_att": lambda: pot["k_att"], "potential.k_rep": lambda: pot["k_rep"],
               "potential.rho0": lambda: pot["rho0"],
               "potential.robots_repel": lambda: sorted(
                   {"tree"} | ({"robot"} if pot.get("robots_repel") else set())
                   | ({"fire"} if pot.get("fires_repel") else set())),
               "robots.max_speed": lambda: round(doc["robots"]["max_speed"] * sim["dt"], 12),
               "sim.startup_steps": lambda: sim.get("startup_steps", 0),
               "sim.allocation": lambda: "distance and energy" if sim.get("allocation") in (
                   "nearest", "nearest-energy") else sim.get("allocation"),
               "robots.battery": lambda: [float(v) for v in doc["robots"]["battery"]],
               "energy.decay_per_step": lambda: en["decay_per_step"],
               "energy.distance_cost": lambda: "positive" if all(
                   en.get(k, 0) > 0 for k in ("distance_cost", "obstacle_cost",
                                              "extinguish_cost")) else "none",
               "energy.low_threshold": lambda: en["low_threshold"],
               "energy.recharge_to": lambda: en.get("recharge_to", 100.0),
               "dock": lambda: list(doc["dock"]["center"]),
               "arena.bounds": lambda: list(doc["arena"]["bounds"])}
        bad = []
        for r in w.data["rows"]:
            read = raw.get(r["keys"][0])
            if read is None:
                bad.append(f"{r['aspect']} (no raw reader)")
                continue
            value = read()
            if not _same(value, r["code"]) or _same(value, r["text"]):
                bad.append(r["aspect"])
        return RecheckResult(not bad, "raw TOML of the script's preset, key by key, against the "
                             "text values", f"{len(w.data['rows'])} differing rows confirmed"
                             if not bad else f"rows not confirmed: {bad}")

    corrected = Corrected(
        "The script follows the text wherever the text fixes a value, except in the listed "
        "rows; where the text is silent the script's values are its own choices.",
        Verdict.proved(f"{len(agree)} rows agree with the text: "
                       + ", ".join(r["aspect"] for r in agree),
                       evidence={"agree": [r["aspect"] for r in agree],
                                 "text_silent": [r["aspect"] for r in silent]}))
    return Verdict.refuted(
        f"text and script differ in {len(differ)} aspects the text fixes: " + "; ".join(
            f"{r['aspect']} (text {r['text']}, code {r['code']})" for r in differ[:4])
        + (" ..." if len(differ) > 4 else "")
        + f"; the text is silent on (or ambiguous about) {len(silent)} more"
        + "".join(f"; {_CONSEQUENCES[r['aspect']]}" for r in rows
                  if "note" in r and r["aspect"] in _CONSEQUENCES),
        Witness("comparison", {"rows": differ}, recheck=recheck), evidence=evidence,
        corrected=corrected)
