"""Assumptions as data: ids, texts and readings parse, validate with one-line errors naming the
key, dump back unchanged, and apply as validated scenario variants."""

import pytest
from suite_helpers import idle_rule_toml

from apfcheck.errors import InvalidScenario
from apfcheck.scenario import (
    Reading,
    alternative_readings,
    apply_reading,
    dumps_scenario,
    load_scenario,
    loads_scenario,
)

BASE = 'name = "a"\n'

TABLES = BASE + "\n" + idle_rule_toml(text="idle robots hold still") + '''
[[assumptions]]
id = "layout"
text = "one tree"
readings = [
    { name = "none", set = { trees = [] } },
    { name = "one", set = { trees = [{ center = [0.5, 0.5], radius = 0.05 }] } },
]
'''


def test_tables_parse_to_ids_texts_and_overrides():
    s = loads_scenario(TABLES)
    idle = s.assumption("idle-rule")
    assert idle.text == "idle robots hold still"
    assert [r.name for r in idle.readings] == ["stop", "avoid"]
    assert idle.readings[1].overrides == (("sim.idle", "avoid"),)
    assert s.assumption("layout").readings[1].as_dict() == {
        "trees": [{"center": [0.5, 0.5], "radius": 0.05}]}


def test_the_reading_in_force_is_not_an_alternative():
    s = loads_scenario(TABLES)
    assert [r.name for r in alternative_readings(s, s.assumption("idle-rule"))] == ["avoid"]
    # The scenario has no trees, so "none" is in force and "one" is the alternative.
    assert [r.name for r in alternative_readings(s, s.assumption("layout"))] == ["one"]


def test_plain_strings_still_load_and_get_positional_ids():
    s = loads_scenario(BASE + 'assumptions = ["first", "second"]\n')
    assert [(a.id, a.text, a.readings) for a in s.assumptions] == [
        ("assumption-1", "first", ()), ("assumption-2", "second", ())]
    assert loads_scenario(dumps_scenario(s)) == s


@pytest.mark.parametrize("text", [TABLES, BASE + 'assumptions = ["x"]\n'])
def test_round_trip(text):
    s = loads_scenario(text)
    assert loads_scenario(dumps_scenario(s)) == s


@pytest.mark.parametrize("preset", ["paper", "paper-code"])
def test_presets_round_trip_and_have_unique_ids(preset):
    s = load_scenario(preset)
    assert loads_scenario(dumps_scenario(s)) == s
    ids = [a.id for a in s.assumptions]
    assert len(ids) == len(set(ids))


def test_paper_covers_the_open_choices_with_alternatives():
    s = load_scenario("paper")
    keys = {k for a in s.assumptions for r in alternative_readings(s, a) for k, _ in r.overrides}
    for key in ("sim.idle", "sim.allocation", "energy.reference", "cbf.alpha", "cbf.d_min",
                "sim.dt", "robots.radius", "potential.fires_repel", "trees"):
        assert key in keys, key
    allocation = {r.name: r.as_dict() for r in s.assumption("allocation").readings}
    assert allocation["nearest"] == {"sim.allocation": "nearest"}
    assert allocation["nearest-energy"] == {"sim.allocation": "nearest-energy"}


def test_every_preset_reading_gives_a_valid_scenario():
    for preset in ("paper", "paper-code"):
        s = load_scenario(preset)
        for a in s.assumptions:
            for r in a.readings:
                v = apply_reading(s, r)
                assert v.name == s.name and v.assumptions == s.assumptions


def test_apply_reading_sets_keys_and_leaves_the_rest():
    s = load_scenario("paper")
    v = apply_reading(s, s.assumption("dynamics-dt").readings[1])
    assert (v.sim.dt, v.sim.steps, v.energy.decay_per_step) == (0.5, 6000, 0.0125)
    assert v.potential == s.potential and v.trees == s.trees
    trees = apply_reading(s, s.assumption("tree-layout").readings[1])
    assert len(trees.trees) == 3


def one_reading(set_text, name="r"):
    return BASE + f'''
[[assumptions]]
id = "x"
text = "t"
readings = [{{ name = "{name}", set = {set_text} }}]
'''


@pytest.mark.parametrize("text, key, shown", [
    (BASE + '[[assumptions]]\ntext = "t"\n', "assumptions[0].id", "missing"),
    (BASE + '[[assumptions]]\nid = "Bad Id"\ntext = "t"\n', "assumptions[0].id", "'Bad Id'"),
    (BASE + '[[assumptions]]\nid = "x"\n', "assumptions[0].text", "missing"),
    (BASE + '[[assumptions]]\nid = "x"\ntext = "  "\n', "assumptions[0].text", "'  '"),
    (BASE + '[[assumptions]]\nid = "x"\ntext = "t"\nwhy = 1\n', "assumptions[0].why",
     "unknown key"),
    (BASE + '[[assumptions]]\nid = "x"\ntext = "t"\n[[assumptions]]\nid = "x"\ntext = "u"\n',
     "assumptions[1].id", "'x'"),
    (one_reading('{ sim.idle = "walk" }'), "assumptions[0].readings[0].set.sim.idle", "'walk'"),
    (one_reading('{ sim.idl = "stop" }'), "assumptions[0].readings[0].set.sim.idl",
     "unknown key"),
    (one_reading('{ sim.dt = -1.0 }'), "assumptions[0].readings[0].set.sim.dt", "-1.0"),
    (one_reading("{}"), "assumptions[0].readings[0].set", "{}"),
    (one_reading('{ name = "b" }'), "assumptions[0].readings[0].set", "name"),
    (one_reading('{ sim.idle = "stop" }', name="Two Words"),
     "assumptions[0].readings[0].name", "'Two Words'"),
    (BASE + '[[assumptions]]\nid = "x"\ntext = "t"\nreadings = [{ name = "a", set = '
            '{ sim.idle = "stop" } }, { name = "a", set = { sim.idle = "avoid" } }]\n',
     "assumptions[0].readings[1].name", "'a'"),
    (BASE + '[[assumptions]]\nid = "x"\ntext = "t"\nreadings = [{ set = { sim.idle = "stop" } }]\n',
     "assumptions[0].readings[0].name", "missing"),
])
def test_bad_assumptions_are_one_line_errors_naming_the_key(text, key, shown):
    with pytest.raises(InvalidScenario) as info:
        loads_scenario(text)
    message = str(info.value)
    assert "\n" not in message
    assert info.value.key == key, message
    assert shown in message


def test_a_reading_is_hashable_with_table_values():
    s = loads_scenario(TABLES)
    assert hash(s) == hash(loads_scenario(dumps_scenario(s)))
    assert isinstance(s.assumption("layout").readings[1], Reading)


def test_new_keys_default_to_todays_behaviour():
    s = loads_scenario(BASE)
    assert (s.sim.idle, s.cbf.alpha, s.cbf.d_min, s.energy.reference) == ("stop", 1.0, None,
                                                                           None)
    assert s.cbf_d_min == 2 * s.robots.radius
    assert s.energy_reference == s.energy.low_threshold
    t = loads_scenario(BASE + '[cbf]\nd_min = 0.2\n[energy]\nreference = 40.0\n')
    assert (t.cbf_d_min, t.energy_reference) == (0.2, 40.0)
    assert loads_scenario(dumps_scenario(t)) == t


def test_a_reading_that_breaks_listed_starts_fails_when_applied_not_when_loaded():
    text = BASE + '''
[robots]
count = 1
battery = [80.0]
positions = [[0.0, 0.94]]

[[assumptions]]
id = "body"
text = "small robots"
readings = [{ name = "big", set = { robots.radius = 0.08 } }]
'''
    s = loads_scenario(text)  # the scenario itself is valid
    with pytest.raises(InvalidScenario, match=r"robots\.positions\[0\]"):
        apply_reading(s, s.assumption("body").readings[0])


def test_the_number_of_readings_is_bounded():
    readings = ", ".join(f'{{ name = "r{i}", set = {{ sim.seed = {i} }} }}' for i in range(65))
    text = BASE + f'[[assumptions]]\nid = "x"\ntext = "t"\nreadings = [{readings}]\n'
    with pytest.raises(InvalidScenario, match="MAX_READINGS") as info:
        loads_scenario(text)
    assert info.value.key == "assumptions[0].readings"
