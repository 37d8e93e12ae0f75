"""scenario.derive: the one validated way to make a variant of a scenario."""

from __future__ import annotations

import pytest

from apfcheck.errors import InvalidScenario
from apfcheck.scenario import apply_reading, derive, load_scenario, parse
from apfcheck.scenario.io import _to_document
from apfcheck.scenario.tracing import record_reads
from apfcheck.sim.loop import with_overrides
from apfcheck.sweep.params import point_scenario


def test_a_variant_is_validated_key_by_key_as_a_file_is():
    s = load_scenario("paper")
    with pytest.raises(InvalidScenario, match=r"^sim\.dt: expected a number > 0\.0, got -1$"):
        derive(s, {"sim.dt": -1})


def test_a_variant_reruns_the_cross_field_checks():
    s = load_scenario("paper")
    with pytest.raises(InvalidScenario, match=r"^robots\.battery\[0\]: exceeds "):
        derive(s, {"energy.recharge_to": 50.0})
    with pytest.raises(InvalidScenario, match=r"^trees\[0\]\.center: lies outside "):
        derive(s, {"trees.0.center": [5.0, 5.0]})


def test_identity_is_kept_only_when_asked():
    s = load_scenario("paper")
    assert derive(s, {"sim.idle": "avoid"}).preset is None
    kept = derive(s, {"sim.idle": "avoid"}, keep_identity=True)
    assert kept.preset == "paper" and kept.name == s.name


def test_readings_go_through_derive_and_keep_identity():
    s = load_scenario("paper")
    reading = s.assumption("idle-rule").readings[-1]
    assert apply_reading(s, reading) == derive(s, reading.overrides)
    assert apply_reading(s, reading).preset == "paper"


def test_unchanged_tables_are_the_bases_own_objects():
    s = load_scenario("paper")
    v = derive(s, {"sim.seed": 7})
    assert v.sim.seed == 7 and v.sim is not s.sim
    assert v.potential is s.potential and v.robots is s.robots and v.trees is s.trees


def test_deriving_is_not_a_read_of_the_base():
    s = load_scenario("paper")
    with record_reads() as keys:
        derive(s, {"sim.steps": 10})
    assert keys == set()


def test_with_overrides_is_a_validated_derive():
    s = load_scenario("paper")
    assert with_overrides(s, steps=10) == derive(s, {"sim.steps": 10})
    with pytest.raises(InvalidScenario, match=r"^sim\.steps: expected an integer in "):
        with_overrides(s, steps=10**9)


def test_a_document_base_and_dropped_readings_make_a_sweep_point():
    doc = _to_document(load_scenario("paper"))
    point = point_scenario(doc, {"robots.radius": 0.05})
    assert point == derive(doc, {"robots.radius": 0.05}, drop_readings=True,
                           validate_readings=True)
    assert not any(k == "robots.radius" for a in point.assumptions for r in a.readings
                   for k, _ in r.overrides)
    assert doc == _to_document(load_scenario("paper"))  # the base document is not modified


def test_a_document_base_is_parsed_like_the_file():
    doc = {"name": "tiny", "robots": {"count": 1, "battery": [80]}}
    assert derive(doc) == parse(doc)
