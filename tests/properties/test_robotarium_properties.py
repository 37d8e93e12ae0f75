"""Property tests of the running Robotarium simulator (package rps) through the robotarium
engine: drawn starts, battery levels, gains and fire layouts around ``paper-code``.

Properties of every drawn episode: rps flags no collision or boundary error (nor an actuator
error), no battery reaches 0, and every fire is out within the step budget.  A failure's
message holds the shrunk scenario as TOML with ``sim.engine = "robotarium"``, which
``apfcheck simulate --scenario FILE`` (or ``--engine robotarium``) replays.

The domain is the script's run and its neighbourhood: starts within 0.05 of the script's,
any headings, batteries within 5 of the script's, gains near the script's (k_att in
[0.8, 1.25], k_rep in [0.2, 0.4]) and fires moved by up to 0.1.  Farther out the properties
fail; the suite's first versions found: starts near the arena's edge give rps boundary errors
in the start-up phase, a robot starting near the low threshold can run dry on the way to the
dock, and with every battery at 35 all five robots go low together, crowd the dock corner,
the barrier pushes one out of the Robotarium's area (boundary error) and no fire is ever put
out (the extinguish freeze).  The last one is kept below as a regression.  ``apfcheck
falsify --engine robotarium`` searches farther out.  Each episode costs rps about 2-3 s, so
the budget is small and fixed.

In CI (``CI=true``) these tests fail when rps is missing instead of skipping.
"""

from __future__ import annotations

import json
import tomllib

import numpy as np
from hypothesis import HealthCheck, given, note, settings
from hypothesis import strategies as st
from suite_helpers import require_rps

from apfcheck.cli import run
from apfcheck.falsify import falsify
from apfcheck.scenario import dumps_scenario, load_scenario, loads_scenario, parse
from apfcheck.sim import simulate
from apfcheck.sim.monitors import battery_never_zero, fires_out_within, no_robotarium_error

require_rps()

CODE = load_scenario("paper-code")
#: Episodes per property run (each is one full rps episode of about 2-3 s).
EPISODES = 6


@st.composite
def robotarium_scenarios(draw):
    doc = tomllib.loads(dumps_scenario(CODE))
    starts = draw(st.lists(st.tuples(st.floats(-0.05, 0.05), st.floats(-0.05, 0.05)),
                           min_size=5, max_size=5), label="start offsets")
    doc["robots"]["positions"] = [[x + dx, y + dy] for (x, y), (dx, dy)
                                  in zip(CODE.robots.positions, starts, strict=True)]
    doc["robots"]["headings"] = draw(st.lists(st.floats(-np.pi, np.pi), min_size=5,
                                              max_size=5), label="headings")
    top = CODE.energy.recharge_to
    offsets = draw(st.lists(st.floats(-5.0, 5.0), min_size=5, max_size=5), label="battery")
    doc["robots"]["battery"] = [min(b + d, top) for b, d in
                                zip(CODE.robots.battery, offsets, strict=True)]
    doc["potential"]["k_att"] = draw(st.floats(0.8, 1.25), label="k_att")
    doc["potential"]["k_rep"] = draw(st.floats(0.2, 0.4), label="k_rep")
    for fire in doc["fires"]:
        dx, dy = draw(st.tuples(st.floats(-0.1, 0.1), st.floats(-0.1, 0.1)),
                      label="fire offset")
        fire["center"] = [fire["center"][0] + dx, fire["center"][1] + dy]
    doc["sim"]["engine"] = "robotarium"
    doc["name"] = "paper-code-robotarium-drawn"
    return parse(doc)


@settings(max_examples=EPISODES, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(robotarium_scenarios())
def test_running_robotarium_keeps_the_properties(s):
    toml = dumps_scenario(s)
    note(toml)
    r = simulate(s, record=False)
    assert r.engine == "robotarium"
    replay = "replay: save this TOML and run apfcheck simulate --scenario FILE\n" + toml
    errors = no_robotarium_error(r)
    assert errors.holds, f"rps flagged {errors.detail}; {replay}"
    battery = battery_never_zero(r)
    assert battery.holds, f"battery reached {battery.margin} at step {battery.step}; {replay}"
    fires = fires_out_within(r)
    assert fires.holds, f"fires not out within the budget: {fires.detail}; {replay}"


def test_a_counterexample_toml_replays_on_the_robotarium_engine(tmp_path, capsys):
    # A deliberately short budget makes fires_out fail; the written TOML must replay on rps
    # with the same outcome, from the command line.
    res = falsify("fires_out", CODE, max_examples=1, steps=20, engine="robotarium")
    assert res.found
    path = tmp_path / "cex.toml"
    path.write_text(res.counterexample.toml, encoding="utf-8")
    assert loads_scenario(res.counterexample.toml).sim.engine == "robotarium"
    direct = simulate(loads_scenario(res.counterexample.toml), record=False)
    out = tmp_path / "replay.json"
    assert run(["simulate", "--scenario", str(path), "--json", str(out)]) == 0
    summary = json.loads(out.read_text(encoding="utf-8"))
    assert summary["engine"] == "robotarium"
    assert summary["steps_run"] == direct.steps_run
    assert summary["final_fire_intensity"] == [float(x) for x in direct.final_intensity]
    assert np.array_equal(summary["initial_poses"], direct.initial_poses)
    capsys.readouterr()


def test_falsify_command_takes_the_engine(tmp_path, capsys):
    code = run(["falsify", "--property", "fires_out", "--scenario", "paper-code", "--engine",
                "robotarium", "--examples", "1", "--steps", "10", "--out", str(tmp_path)])
    assert code == 0
    written = list(tmp_path.glob("*.toml"))
    assert len(written) == 1
    assert loads_scenario(written[0].read_text(encoding="utf-8")).sim.engine == "robotarium"
    capsys.readouterr()


def test_all_robots_low_together_crowd_the_dock_out_of_bounds():
    # The shrunk counterexample of a wider domain: every battery 35, k_att 0.8, k_rep 0.2,
    # headings 0.  rps flags a boundary error near the dock and no fire is ever put out.
    doc = tomllib.loads(dumps_scenario(CODE))
    doc["robots"]["battery"] = [35.0] * 5
    doc["robots"]["headings"] = [0.0] * 5
    doc["potential"]["k_att"], doc["potential"]["k_rep"] = 0.8, 0.2
    doc["sim"]["engine"] = "robotarium"
    doc["sim"]["steps"] = 1450
    r = simulate(parse(doc), record=False)
    boundary = r.events_of("boundary")
    assert boundary and all(e.detail["source"] == "rps" for e in boundary)
    assert r.fires_out_step == (None, None, None)
