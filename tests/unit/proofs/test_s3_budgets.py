"""The simulation claims read their work budgets (seeds swept, replay window, witness tries)
from the Settings of the run, not from module constants."""

import dataclasses
from types import SimpleNamespace

import numpy as np

from apfcheck.replay import Replayed
from apfcheck.scenario import dumps_scenario, load_scenario
from apfcheck.settings import get_profile
from proofs import claim_s3_simulation as sim

QUICK, CI = get_profile("quick"), get_profile("ci")


def _short_paper(steps: int):
    s = load_scenario("paper")
    return dataclasses.replace(s, sim=dataclasses.replace(s.sim, steps=steps))


def test_the_seed_sweep_is_capped_by_max_sweep_seeds():
    # ci's 5000 samples ask for 25 seeds; the cap is the profile's, whatever it is set to.
    assert sim._sweep_size(CI) == CI.max_sweep_seeds == 24
    assert sim._sweep_size(CI.replace(max_sweep_seeds=6)) == 6
    assert sim._sweep_size(QUICK) == 10  # 2000 // 200, under the cap
    ctx = SimpleNamespace(scenario=_short_paper(5), settings=CI.replace(max_sweep_seeds=4))
    runs, budget = sim._runs(ctx)
    assert len(runs) == budget["episodes"] == 5  # the preset's own episode and 4 seeds


def test_the_replay_window_is_the_one_the_witness_was_built_with():
    toml = dumps_scenario(_short_paper(80))
    step = 40
    found = {}
    for window in (0, 25):
        w, rep = sim._replayed_witness(toml, step, (0, 1), sim._measure_overlap,
                                       window=window)
        found[window] = rep
        assert "replay_window" not in w.data  # the witness's data (and the report) unchanged
        res = w.recheck(w)
        assert res.method.endswith(f"within +-{window} steps")
    # Window 0 measures the witness step only; 25 steps either side take the closest approach
    # over steps 15..65, which is no farther.
    assert found[0].step == step
    assert 15 <= found[25].step <= 65 and found[25].value <= found[0].value
    tr = sim._replay(w, 25)
    assert tr.steps_run == step + 25 + 1
    assert list(sim._window(w, tr, 25)) == list(range(15, 66))


def test_the_tree_claim_tries_witness_tries_episodes(monkeypatch):
    tried = []

    def witness_of(toml, m, window):
        tried.append((toml, window))
        return None, Replayed(False, None, None, "")

    monkeypatch.setattr(sim, "_tree_witness", witness_of)
    monkeypatch.setattr(sim, "_fixed_toml", lambda toml: toml)
    monkeypatch.setattr(sim, "_tree_small_dt", lambda ctx: None)
    bad = [(f"toml{k}", SimpleNamespace(margin=-1.0 + k / 10, holds=False, step=3, robots=(0,),
                                        detail={"tree": 0})) for k in range(6)]
    monkeypatch.setattr(sim, "_runs", lambda ctx: ([(t, None) for t, _ in bad], {}))
    monkeypatch.setattr(sim, "no_tree_entry", lambda r: None)
    monkeypatch.setattr(sim, "_measured", lambda runs, monitor: bad)
    settings = QUICK.replace(witness_tries=4, replay_window=7)
    # @claim attaches metadata only: the function is called as the runner calls it.
    v = sim.check_no_tree_collisions(SimpleNamespace(settings=settings))
    assert tried == [(f"toml{k}", 7) for k in range(4)]
    assert v.status.value == "INCONCLUSIVE"
    assert "witness_tries=4 exhausted: 4 tried, each within replay_window=7" in \
        v.evidence["reason"]
    assert np.allclose(v.evidence["finder_margins"], [-1.0, -0.9, -0.8, -0.7])
