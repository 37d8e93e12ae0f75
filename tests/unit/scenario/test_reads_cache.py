"""reads_cache: a value is reused only for a scenario equal at every key its computation read
(and in name); the reads still reach the enclosing block; the certified enumeration uses it, so a
re-run under a reading of ``sim.*`` reuses the enumeration and gets the same report."""

import dataclasses

import pytest

from apfcheck.equilibria import find_critical_points
from apfcheck.equilibria.certify import _enumerate_cached
from apfcheck.scenario import load_scenario
from apfcheck.scenario.tracing import reads_cache, record_reads


@pytest.fixture
def paper():
    return load_scenario("paper")


def with_(s, section, **changes):
    return dataclasses.replace(s, **{section: dataclasses.replace(getattr(s, section),
                                                                  **changes)})


def make_cache():
    calls = []

    @reads_cache(maxsize=4)
    def reach(s, scale):
        calls.append(scale)
        return [s.robots.max_speed * scale]  # a fresh object per computation

    return reach, calls


def test_a_key_never_read_may_differ(paper):
    reach, calls = make_cache()
    first = reach(paper, 2.0)
    assert reach(with_(paper, "sim", dt=paper.sim.dt / 2), 2.0) is first
    assert calls == [2.0] and reach.cache_info().hits == 1


def test_a_key_read_or_another_argument_or_name_that_differs_misses(paper):
    reach, calls = make_cache()
    reach(paper, 2.0)
    faster = with_(paper, "robots", max_speed=paper.robots.max_speed * 2)
    assert reach(faster, 2.0) == [paper.robots.max_speed * 4]
    reach(paper, 3.0)
    reach(dataclasses.replace(paper, name="renamed"), 2.0)
    assert calls == [2.0, 2.0, 3.0, 2.0] and reach.cache_info().hits == 0


def test_signed_zero_is_not_the_same_input(paper):
    @reads_cache()
    def x0(s):
        return s.dock.center[0]

    s = with_(paper, "dock", center=(0.0, 0.5))
    x0(s)
    x0(with_(paper, "dock", center=(-0.0, 0.5)))
    assert x0.cache_info().misses == 2


def test_a_hit_still_records_its_reads(paper):
    reach, _ = make_cache()
    reach(paper, 2.0)
    other = with_(paper, "sim", dt=0.5)
    with record_reads() as keys:
        reach(other, 2.0)
    assert keys == {"robots.max_speed"} and reach.cache_info().hits == 1


def test_the_enumeration_is_reused_under_a_sim_reading_and_equals_a_fresh_one(paper):
    _enumerate_cached.cache_clear()
    goal = (0.0, -0.5)
    first = find_critical_points(paper, goal, revalidate=False)
    other = with_(paper, "sim", dt=paper.sim.dt / 3, steps=paper.sim.steps + 7)
    with record_reads() as keys:
        again = find_critical_points(other, goal, revalidate=False)
    assert again is first and _enumerate_cached.cache_info().hits == 1
    assert keys and not any(k.startswith("sim.") for k in keys)
    _enumerate_cached.cache_clear()
    fresh = find_critical_points(other, goal, revalidate=False)
    timeless = {**first.stats, "seconds": None}
    assert dataclasses.replace(fresh, stats={**fresh.stats, "seconds": None}) == \
        dataclasses.replace(first, stats=timeless)
    # A potential key the enumeration reads does change it.
    stronger = with_(paper, "potential", k_rep=paper.potential.k_rep * 2)
    assert find_critical_points(stronger, goal, revalidate=False) is not first
    assert _enumerate_cached.cache_info().hits == 0
