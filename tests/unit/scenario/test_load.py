"""Loading the shipped presets: their values match docs/paper-vs-code.md, they round-trip
through TOML, and their sampled starts are deterministic and free."""

import dataclasses
import math
import tomllib

import numpy as np
import pytest

from apfcheck.errors import InvalidScenario
from apfcheck.scenario import (
    PRESETS,
    Scenario,
    dumps_scenario,
    initial_positions,
    load_scenario,
    loads_scenario,
    parse,
)

FIRES = [(-0.8, 0.5), (0.0, -0.5), (0.5, 0.5)]

# Values stated in docs/paper-vs-code.md, preset by preset.
EXPECTED = {
    "paper": {
        "trees": [(0.100368, -0.185595), (-0.360571, -0.078927)],
        "steps": 3000,
        "dt": 1.0,
        "fires_repel": False,
        "robots_repel": True,
        "fire_rho0": (0.2,),
        "allocation": "nearest-energy",
        "dynamics": "single_integrator",
        "pause_when_any_low": False,
    },
    "paper-code": {
        "trees": [(0.100368, -0.078927), (-0.360571, 0.275185), (-0.185595, 0.275204)],
        "steps": 4000,
        "dt": 0.033,
        "fires_repel": True,
        "robots_repel": False,
        "fire_rho0": (0.2, 0.21),
        "allocation": "fixed-order",
        "dynamics": "unicycle",
        "pause_when_any_low": True,
    },
}


@pytest.fixture(params=PRESETS)
def preset(request) -> str:
    return request.param


def test_presets_are_the_two_documented_ones():
    assert set(PRESETS) == {"paper", "paper-code"}


def test_preset_loads_by_name_as_a_scenario(preset):
    s = load_scenario(preset)
    assert isinstance(s, Scenario)
    assert s.name == preset


def test_preset_is_valid_when_parsed_from_its_own_dump(preset):
    # parse() re-runs every validation, including the geometric cross-checks.
    s = load_scenario(preset)
    assert parse(tomllib.loads(dumps_scenario(s))) == s


def test_dump_loads_back_to_an_equal_scenario(preset):
    s = load_scenario(preset)
    text = dumps_scenario(s)
    again = loads_scenario(text)
    assert again == s
    # And the dump is a fixed point: dumping the reloaded scenario gives the same text.
    assert dumps_scenario(again) == text


def test_dump_written_to_a_file_loads_back_by_path(preset, tmp_path):
    s = load_scenario(preset)
    path = tmp_path / f"{preset}.toml"
    path.write_text(dumps_scenario(s), encoding="utf-8")
    assert load_scenario(path) == s
    assert load_scenario(str(path)) == s


def test_trees_match_reference(preset):
    s = load_scenario(preset)
    # docs/paper-vs-code.md states six decimals; paper-code keeps the draw at full precision.
    assert [(round(x, 6), round(y, 6)) for x, y in (t.center for t in s.trees)] \
        == EXPECTED[preset]["trees"]
    assert all(t.radius == 0.05 for t in s.trees)


def test_paper_code_trees_are_the_seed_42_draw():
    # docs/paper-vs-code.md: numpy.random.seed(42); numpy.random.uniform(0.4, -0.4, (2, 3)),
    # row 0 the x values and row 1 the y values.
    draw = np.random.RandomState(42).uniform(0.4, -0.4, (2, 3))
    expected = list(zip(draw[0].tolist(), draw[1].tolist(), strict=True))
    assert [t.center for t in load_scenario("paper-code").trees] == expected


def test_paper_has_two_trees_where_the_code_has_three():
    assert len(load_scenario("paper").trees) == 2
    assert len(load_scenario("paper-code").trees) == 3


def test_run_control_matches_reference(preset):
    s = load_scenario(preset)
    want = EXPECTED[preset]
    assert s.sim.steps == want["steps"]
    assert s.sim.dt == want["dt"]
    assert s.sim.seed == 42
    assert s.sim.allocation == want["allocation"]
    assert s.robots.dynamics == want["dynamics"]
    assert s.fire.pause_when_any_low is want["pause_when_any_low"]


def test_repulsion_settings_match_reference(preset):
    p = load_scenario(preset).potential
    want = EXPECTED[preset]
    assert p.fires_repel is want["fires_repel"]
    assert p.robots_repel is want["robots_repel"]
    assert p.fire_rho0 == want["fire_rho0"]
    assert (p.k_att, p.k_rep, p.rho0, p.distance) == (1.0, 0.3, 0.2, "center")


def test_shared_parameters_match_section_1_5(preset):
    s = load_scenario(preset)
    assert [f.center for f in s.fires] == FIRES
    assert all((f.radius, f.intensity) == (0.21, 1.0) for f in s.fires)
    assert (s.dock.center, s.dock.radius) == ((0.9, -0.9), 0.1)
    assert s.arena.bounds == (-1.0, 1.0, -1.0, 1.0)
    assert s.robots.count == 5
    assert s.robots.battery == (95.0, 90.0, 95.0, 55.0, 85.0)
    assert (s.robots.radius, s.robots.max_speed) == (0.055, 0.1)
    assert (s.energy.decay_per_step, s.energy.low_threshold) == (0.025, 25.0)
    assert (s.fire.reduction_rate, s.fire.threshold) == (0.001, 0.01)


def test_paper_code_steps_move_millimetres_not_tenths():
    # docs/paper-vs-code.md: velocity 0.1 is m/s, so one Euler step of 0.033 s moves about 3.3 mm.
    assert load_scenario("paper-code").step_length == pytest.approx(0.0033)
    assert load_scenario("paper").step_length == pytest.approx(0.1)


def test_assumptions_are_recorded(preset):
    s = load_scenario(preset)
    assert len(s.assumptions) > 0
    assert all(a.id and a.text.strip() for a in s.assumptions)
    assert len({a.id for a in s.assumptions}) == len(s.assumptions)
    assert s.description.strip()


def test_initial_positions_are_deterministic(preset):
    first = initial_positions(load_scenario(preset))
    second = initial_positions(load_scenario(preset))
    assert first.shape == (5, 2)
    assert first.dtype == float
    np.testing.assert_array_equal(first, second)


def test_initial_positions_depend_on_the_seed(preset):
    s = load_scenario(preset)
    # Sampled starts only (paper-code lists the script's starts).
    s = dataclasses.replace(s, robots=dataclasses.replace(s.robots, positions=None))
    other = dataclasses.replace(s, sim=dataclasses.replace(s.sim, seed=s.sim.seed + 1))
    assert not np.array_equal(initial_positions(s), initial_positions(other))


def test_initial_positions_are_free(preset):
    s = load_scenario(preset)
    # Sampled starts (paper-code lists the script's, one of them outside the forest arena).
    s = dataclasses.replace(s, robots=dataclasses.replace(s.robots, positions=None))
    p = initial_positions(s)
    r = s.robots.radius
    xmin, xmax, ymin, ymax = s.arena.bounds
    # The whole body is inside the arena, not only the centre.
    assert np.all(p[:, 0] >= xmin + r) and np.all(p[:, 0] <= xmax - r)
    assert np.all(p[:, 1] >= ymin + r) and np.all(p[:, 1] <= ymax - r)
    for tree in s.trees:
        gaps = np.linalg.norm(p - np.asarray(tree.center), axis=1) - tree.radius - r
        assert np.all(gaps >= 0), gaps
    for i in range(len(p)):
        for j in range(i):
            assert math.dist(p[i], p[j]) >= 2 * r


def test_sampled_starts_pass_the_explicit_start_validation(preset):
    # Writing the drawn starts into the file must give a scenario that validates.
    s = load_scenario(preset)
    p = initial_positions(s)
    listed = dataclasses.replace(
        s, robots=dataclasses.replace(s.robots, positions=tuple(map(tuple, p.tolist()))))
    again = loads_scenario(dumps_scenario(listed))
    np.testing.assert_array_equal(initial_positions(again), p)


def test_initial_positions_returns_listed_starts():
    s = parse({"name": "listed", "robots": {"count": 2, "battery": [50, 60],
                                            "positions": [[0.5, 0.5], [-0.5, 0.25]]}})
    np.testing.assert_array_equal(initial_positions(s), [[0.5, 0.5], [-0.5, 0.25]])


def test_initial_positions_reports_an_arena_too_small_to_sample():
    # 12 bodies are under the packing bound of this arena (14) but random draws rarely fit them.
    s = parse({"name": "crowded", "arena": {"bounds": [-0.2, 0.2, -0.2, 0.2]},
               "dock": {"center": [0.0, 0.0]},
               "robots": {"count": 12, "battery": [50.0] * 12}})
    with pytest.raises(InvalidScenario) as info:
        initial_positions(s, max_tries=500)
    assert info.value.key == "robots.positions"
    assert "12" in str(info.value)


def test_robot_count_the_arena_cannot_hold_is_rejected_at_check():
    # Found by `scenario check`, not at simulate time.
    with pytest.raises(InvalidScenario) as info:
        parse({"name": "crowded", "arena": {"bounds": [-0.2, 0.2, -0.2, 0.2]},
               "dock": {"center": [0.0, 0.0]},
               "robots": {"count": 20, "battery": [50.0] * 20}})
    assert info.value.key == "robots.count"
    assert "cannot fit" in str(info.value) and "at most 14" in str(info.value)


def test_missing_file_names_the_scenario_argument(tmp_path):
    missing = tmp_path / "nope.toml"
    with pytest.raises(InvalidScenario) as info:
        load_scenario(missing)
    assert info.value.key == "scenario"
    assert str(info.value).startswith("scenario: ")
    assert "nope.toml" in str(info.value)
    assert "\n" not in str(info.value)


def test_unknown_preset_name_is_reported_like_a_missing_file():
    with pytest.raises(InvalidScenario) as info:
        load_scenario("paper-cod")
    assert info.value.key == "scenario"
    assert "'paper-cod'" in str(info.value)
    assert "paper-code" in str(info.value)  # the message lists the presets


def test_non_utf8_file_is_an_invalid_scenario(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes('name = "café"\n'.encode("latin-1"))
    with pytest.raises(InvalidScenario) as info:
        load_scenario(path)
    assert info.value.key == "scenario"


def test_directory_is_an_invalid_scenario(tmp_path):
    with pytest.raises(InvalidScenario) as info:
        load_scenario(tmp_path)
    assert info.value.key == "scenario"
