"""A falsification campaign over Dask tasks: disjoint seeds, best counterexample, replayable."""

import dataclasses

import pytest

from apfcheck.falsify.campaign import run_campaign
from apfcheck.falsify.search import falsify
from apfcheck.scenario import load_scenario

distributed = pytest.importorskip("distributed")


@pytest.mark.slow
def test_campaign_records_seeds_and_the_winner_replays():
    s = load_scenario("paper")
    bad = dataclasses.replace(s, sim=dataclasses.replace(s.sim, dt=6.0))
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                  dashboard_address=":0") as cluster, \
            distributed.Client(cluster) as client:
        res = run_campaign("tree_entry", bad, client=client, tasks=2, examples=6, seed=5,
                           steps=30)
    assert [t["seed"] for t in res.tasks] == [5, 6]
    assert res.found
    margins = [t["margin"] for t in res.tasks if t["found"]]
    assert res.best.counterexample.monitor.margin == min(margins)
    # The recorded seed and budget reproduce the winning search on one machine.
    again = falsify("tree_entry", bad, max_examples=res.best.examples, seed=res.best.seed,
                    steps=30)
    assert again.counterexample.toml == res.best.counterexample.toml
