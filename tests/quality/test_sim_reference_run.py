"""The compiled simulator against an independent per-robot-loop implementation.

The loop in ``benchmarks/bench_sim.py`` restates the published script's step in plain Python
(one robot, one repeller at a time, numpy norms).  Unfiltered ``paper-code`` runs of both must
agree: same fire-out steps and the same final state to rounding.
"""

import dataclasses
import importlib.util
import sys
from pathlib import Path

import numpy as np

from apfcheck.scenario import load_scenario
from apfcheck.sim import simulate

BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_sim.py"


def _loop_episode():
    spec = importlib.util.spec_from_file_location("bench_sim", BENCH)
    module = importlib.util.module_from_spec(spec)
    # The script imports its sibling timing.py, as it does when run from benchmarks/.
    sys.path.insert(0, str(BENCH.parent))
    try:
        spec.loader.exec_module(module)
    finally:
        sys.path.remove(str(BENCH.parent))
    return module.loop_episode


def test_matches_independent_loop():
    s = load_scenario("paper-code")
    s = dataclasses.replace(s, sim=dataclasses.replace(s.sim, filter="none", steps=900))
    steps, out, x, th, batt = _loop_episode()(s)
    r = simulate(s, record=False)
    assert r.steps_run == steps
    assert list(r.fires_out_step) == out
    np.testing.assert_allclose(r.final_battery, batt, atol=1e-9)
    full = simulate(s, record=True)
    np.testing.assert_allclose(full.positions[-1], x, atol=1e-9)
    np.testing.assert_allclose(np.cos(full.headings[-1] - th), 1.0, atol=1e-9)
