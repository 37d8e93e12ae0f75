"""The census of every choice: each scenario key a check can read is fixed by the text, declared
by an assumption, or named by the result as its own choice; nothing else.

The census is complete over the keys :mod:`apfcheck.scenario.tracing` can record at all (the
first test proves the two vocabularies are the same), so a scenario whose census has no
uncovered key leaves no key a check reads uncovered, whichever check reads it.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from apfcheck.errors import InvalidScenario
from apfcheck.scenario import apply_variant, dumps_scenario, load_scenario, loads_scenario
from apfcheck.scenario.census import census, undeclared
from apfcheck.scenario.model import scenario_keys
from apfcheck.scenario.tracing import _all_keys

FOREST = Path(__file__).resolve().parents[2] / "cli" / "data" / "forest7.toml"
SCENARIOS = ("paper", "paper-code", str(FOREST))


@pytest.mark.parametrize("ref", SCENARIOS)
def test_the_census_vocabulary_is_what_tracing_records(ref):
    s = load_scenario(ref)
    assert set(scenario_keys()) == _all_keys(s)
    assert [r.key for r in census(s).rows] == list(scenario_keys())


@pytest.mark.parametrize("ref", SCENARIOS)
def test_every_key_is_fixed_by_the_text_or_declared(ref):
    c = census(load_scenario(ref))
    assert c.uncovered == (), [(r.key, r.detail) for r in c.rows if r.kind == "uncovered"]
    for row in c.rows:
        assert row.by, row
        if row.kind == "text":
            assert row.by.startswith("fixed[") and "§" in row.by
            assert row.detail.startswith(("'", "unset: not a parameter of")), row


@pytest.mark.parametrize("name", ["paper", "paper-code"])
def test_every_reading_of_a_preset_cites_the_text_it_interprets(name):
    s = load_scenario(name)
    for a in s.assumptions:
        for r in a.readings:
            assert "§" in r.cites and "'" in r.cites, (a.id, r.name)
    for f in s.fixed:
        assert f.source.startswith("§") and f.quote.strip()


def test_explicit_text_has_no_reading_and_surface_is_a_variant():
    s = load_scenario("paper")
    assert census(s).row("potential.distance").kind == "text"
    setters = [(a.id, r.name) for a in s.assumptions for r in a.readings
               if any(k == "potential.distance" for k, _ in r.overrides)]
    assert setters == []
    (variant,) = s.variants
    assert (variant.name, dict(variant.overrides)) == ("surface",
                                                       {"potential.distance": "surface"})
    v = apply_variant(s, "surface")
    assert (v.name, v.potential.distance, v.preset, v.variants) == ("paper+surface", "surface",
                                                                     None, ())
    assert census(v).uncovered == ()
    assert census(v).row("potential.distance").by == "assumption variant-surface"
    assert loads_scenario(dumps_scenario(v)) == v


def test_a_reading_of_a_key_the_text_fixes_is_rejected_with_its_key():
    text = ('name = "x"\n[[fixed]]\nsource = "§1.5"\nquote = "k_att: 1.0"\n'
            'set = { potential.k_att = 1.0 }\n[[assumptions]]\nid = "gain"\ntext = "t"\n'
            'readings = [{ name = "one", set = { potential.k_att = 1.0 } },\n'
            '            { name = "two", set = { potential.k_att = 2.0 } }]\n')
    with pytest.raises(InvalidScenario) as info:
        loads_scenario(text)
    assert info.value.key == "assumptions[0].readings[0].set.potential.k_att"
    assert "fixed by the source text (fixed[0], §1.5)" in str(info.value)


def test_an_assumption_may_not_declare_a_fixed_key_nor_an_unknown_one():
    base = ('name = "x"\n[[fixed]]\nsource = "§1.5"\nquote = "k_att: 1.0"\n'
            'set = { potential.k_att = 1.0 }\n')
    with pytest.raises(InvalidScenario) as info:
        loads_scenario(base + '[[assumptions]]\nid = "a"\ntext = "t"\n'
                       'keys = ["potential.k_att"]\n')
    assert info.value.key == "assumptions[0].keys[0]"
    with pytest.raises(InvalidScenario) as info:
        loads_scenario('name = "x"\n[[assumptions]]\nid = "a"\ntext = "t"\nkeys = ["sim.dtt"]\n')
    assert info.value.key == "assumptions[0].keys[0]" and "sim.dtt" in str(info.value)
    with pytest.raises(InvalidScenario) as info:
        loads_scenario('name = "x"\n[[fixed]]\nsource = "§1"\nquote = "q"\n'
                       'set = { sim.dtt = 1.0 }\n')
    assert info.value.key.startswith("fixed[0].set")


def test_a_file_that_departs_from_its_fixed_entry_loads_and_shows_the_gap():
    s = load_scenario("paper")
    moved = loads_scenario(dumps_scenario(dataclasses.replace(
        s, potential=dataclasses.replace(s.potential, k_att=2.0))))
    row = census(moved).row("potential.k_att")
    assert row.kind == "uncovered" and "differs from the text" in row.detail
    assert undeclared(moved, {"potential.k_att", "sim.dt"}) == ("potential.k_att",)
    assert undeclared(moved, {"potential.k_att"}, choices={"potential.k_att"}) == ()


def test_plain_string_assumptions_cover_nothing_and_family_parameters_follow_their_family():
    s = loads_scenario('name = "bare"\nassumptions = ["my own forest"]\n')
    c = census(s)
    assert set(c.uncovered) == set(scenario_keys())
    assert "unset, and potential.repulsive is uncovered" in c.row("potential.kappa").detail
    paper = census(load_scenario("paper"))
    assert paper.row("potential.kappa").kind == "text"
    assert "not a parameter of the 'khatib' family" in paper.row("potential.kappa").detail


def test_a_preset_reading_of_the_robot_radius_obeys_section_1_1():
    s = load_scenario("paper")
    trees = min(t.radius for t in s.trees)
    radius = s.assumption("robot-radius")
    obeying = [r for r in radius.readings if dict(r.overrides)["robots.radius"] < trees]
    assert obeying and all("§1.1" in r.cites for r in obeying)


def test_the_census_names_the_reading_in_force_and_the_others():
    row = census(load_scenario("paper")).row("cbf.variant")
    assert (row.kind, row.by, row.value) == ("assumption", "assumption cbf-qp", "centralised")
    assert row.readings == ("per-robot",) and row.detail.startswith("reading in force: joint")
