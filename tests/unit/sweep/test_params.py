"""Sweep parameters: parsing against the base scenario, sampling, overrides."""

import pytest

from apfcheck.errors import InvalidArgument, InvalidScenario
from apfcheck.scenario import load_scenario
from apfcheck.scenario.io import _to_document
from apfcheck.sweep.params import (
    ParamRange,
    Sample,
    parse_param,
    parse_sample,
    point_scenario,
    sample_points,
    swept_readings,
)

DOC = _to_document(load_scenario("paper-code"))


@pytest.mark.parametrize(("text", "needle"), [
    ("potential.k_ref=0:1:2", "unknown scenario key 'potential.k_ref'"),
    ("potential.distance=0:1:2", "is not a number"),
    ("potential.robots_repel=0:1:2", "is not a number"),
    ("potential.k_rep=0.4:0.1:4", "LO must not exceed HI"),
    ("potential.k_rep=0.1:0.4", "expected LO:HI:N"),
    ("potential.k_rep=0.1:0.4:0", "N must be in"),
    ("potential.k_rep=a:0.4:2", "must be numbers"),
    ("potential.k_rep=0.1:nan:2", "must be finite"),
    ("k_rep", "expected NAME=LO:HI:N"),
])
def test_bad_param_is_one_named_error(text, needle):
    with pytest.raises(InvalidArgument, match=needle):
        parse_param(text, DOC)


def test_list_items_are_addressed_by_index():
    r = parse_param("trees.1.radius=0.01:0.05:3", DOC)
    s = point_scenario(DOC, {r.path: 0.03})
    assert s.trees[1].radius == 0.03 and s.trees[0].radius == 0.05


def test_grid_is_the_full_product_with_exact_decimals():
    ranges = [parse_param("potential.k_rep=0.1:0.4:4", DOC),
              parse_param("potential.rho0=0.15:0.3:4", DOC)]
    pts = sample_points(ranges, Sample("grid"))
    assert len(pts) == 16
    assert {"potential.k_rep": 0.3, "potential.rho0": 0.2} in pts


def test_lhs_is_seeded_and_stratified():
    r = [ParamRange("a", 0.0, 1.0, 1), ParamRange("b", 0.0, 1.0, 1)]
    a = sample_points(r, parse_sample("lhs:8"), seed=3)
    assert a == sample_points(r, parse_sample("lhs:8"), seed=3)
    assert a != sample_points(r, parse_sample("lhs:8"), seed=4)
    # Latin hypercube: one point per eighth of each axis.
    assert sorted(int(p["a"] * 8) for p in a) == list(range(8))


def test_integer_keys_are_rounded():
    r = parse_param("robots.count=1:3:3", DOC)
    assert [p["robots.count"] for p in sample_points([r], Sample("grid"))] == [1, 2, 3]


def test_invalid_point_raises_the_loader_error():
    with pytest.raises(InvalidScenario, match=r"potential\.k_rep"):
        point_scenario(DOC, {"potential.k_rep": -1.0})


def test_override_drops_preset_identity():
    assert point_scenario(DOC, {"potential.k_rep": 0.3}).preset is None


def test_readings_that_set_a_swept_key_are_dropped_at_the_point():
    # A sweep over cbf.alpha and sim.dt fixes them: the sensitivity pass at a point must not
    # re-run the claim under the preset's alpha or dt readings, which would overwrite them.
    doc = _to_document(load_scenario("paper"))
    fixed = swept_readings(doc, ["cbf.alpha", "sim.dt"])
    assert {"cbf-alpha/fast", "cbf-alpha/slow", "dynamics-dt/half-step"} <= set(fixed)
    assert not any(r.startswith(("cbf-d-min/", "idle-rule/")) for r in fixed)
    s = point_scenario(doc, {"cbf.alpha": 1.5, "sim.dt": 0.5})
    by_id = {a.id: a for a in s.assumptions}
    assert by_id["cbf-alpha"].readings == () and by_id["dynamics-dt"].readings == ()
    assert len(by_id["cbf-d-min"].readings) == 2 and len(by_id["idle-rule"].readings) == 2
    assert s.cbf.alpha == 1.5 and s.sim.dt == 0.5
    # A reading of a whole table counts when a key inside it is swept.
    assert "tree-layout/two-trees" in swept_readings(doc, ["trees.0.radius"])
