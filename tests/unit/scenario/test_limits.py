"""Input limits.

Each test here failed on the loader before the limits existed: it crashed, hung, took minutes,
or accepted what it now refuses.  The files are built small enough to keep every test fast.
"""

import os
import time

import numpy as np
import pytest

from apfcheck.errors import InvalidScenario
from apfcheck.scenario import (
    Arena,
    initial_positions,
    limits,
    load_scenario,
    loads_scenario,
    parse,
)
from apfcheck.sim import apf_force


def rejected(text: str) -> InvalidScenario:
    with pytest.raises(InvalidScenario) as info:
        loads_scenario(text)
    message = str(info.value)
    assert "\n" not in message and len(message) < 400
    return info.value


# ---------------------------------------------------------------- defect 1: huge integers

def test_integer_over_python_digit_limit_is_invalid_scenario_with_its_position():
    err = rejected('name = "a"\n[sim]\nsteps = ' + "9" * 5000 + "\n")
    assert err.key == "line 3, column 9"
    assert "4300 digits" in str(err) and "TOML_MAX_INT_DIGITS" in str(err)


def test_integer_under_the_digit_limit_is_range_checked_by_key():
    err = rejected('name = "a"\n[sim]\nsteps = ' + "9" * 4000 + "\n")
    assert err.key == "sim.steps"


# ---------------------------------------------------------------- defect 2: quadratic parser

@pytest.mark.parametrize("text, what", [
    ('name = "a"\n' + "a" + ".a" * 100_000 + " = 1\n", "dotted key of 100001 parts"),
    ('name = "a"\n[' + "a" + ".a" * 100_000 + "]\n", "table header of 100001 parts"),
    ('name = "a"\n[[' + "a" + ".a" * 100_000 + "]]\n", "table header of 100001 parts"),
    ('name = "a"\nx = {' + "a" + ".a" * 50_000 + " = 1}\n", "dotted key of 50001 parts"),
])
def test_deep_keys_are_refused_before_parsing_in_linear_time(text, what):
    start = time.process_time()
    err = rejected(text)
    # Before the pre-scan this took 30 s to over 120 s; a generous bound, not a benchmark.
    assert time.process_time() - start < 5
    assert what in str(err) and "MAX_KEY_PARTS" in str(err)
    assert err.key.startswith("line 2, column ")


def test_a_key_at_the_depth_limit_reaches_the_validator():
    key = ".".join(["sim"] * limits.MAX_KEY_PARTS)
    err = rejected(f'name = "a"\n{key} = 1\n')
    assert err.key.startswith("sim.")  # parsed, then named by the validator


def test_over_long_key_is_refused_truncated_and_says_so():
    err = rejected('name = "a"\n' + "k" * 100_000 + " = 1\n")
    assert "MAX_KEY_CHARS" in str(err) and "truncated, 100000 characters" in str(err)
    assert len(str(err)) < 300


def test_unknown_key_under_the_length_limit_is_truncated_in_the_message():
    err = rejected('name = "a"\n' + "k" * 120 + " = 1\n")
    assert "unknown key" in str(err) and "truncated, 120 characters" in str(err)


@pytest.mark.parametrize("text", [
    'name = "a.b.c.d.e.f.g.h.i.j.k.l.m.n.o.p.q.r.s"\n',
    'name = "a"\ndescription = """\n[a.b.c.d.e.f.g.h.i.j.k.l.m.n.o.p.q.r.s]\n"""\n',
    "name = 'a'\nassumptions = [\n  'x.y',\n  \"a.b.c.d.e.f.g.h.i.j.k.l.m.n.o.p.q.r\",\n]\n",
    'name = "a" # [a.b.c.d.e.f.g.h.i.j.k.l.m.n.o.p.q.r.s]\n'
    '[robots]\ncount = 1\nbattery = [1.5]\npositions = [\n  [0.1, 0.2],\n]\n',
])
def test_prescan_does_not_refuse_dots_in_values_strings_or_comments(text):
    assert loads_scenario(text).name  # valid scenarios load


def test_file_size_is_capped_before_reading(tmp_path):
    path = tmp_path / "big.toml"
    path.write_text('name = "a"\n' + "#" * limits.MAX_FILE_BYTES + "\n")
    with pytest.raises(InvalidScenario) as info:
        load_scenario(path)
    assert info.value.key == "scenario" and "MAX_FILE_BYTES" in str(info.value)


# ---------------------------------------------------------------- defect 4: special files

def test_dev_zero_is_refused_without_reading():
    with pytest.raises(InvalidScenario) as info:
        load_scenario("/dev/zero")
    assert "not a regular file" in str(info.value)


def test_fifo_is_refused_without_blocking(tmp_path):
    fifo = tmp_path / "scenario.toml"
    os.mkfifo(fifo)
    with pytest.raises(InvalidScenario) as info:
        load_scenario(fifo)  # before the fix this blocked forever waiting for a writer
    assert "not a regular file" in str(info.value)


def test_folder_is_refused(tmp_path):
    with pytest.raises(InvalidScenario) as info:
        load_scenario(tmp_path)
    assert "is a folder" in str(info.value)


# ---------------------------------------------------------------- minor items

def test_utf8_bom_is_accepted(tmp_path):
    path = tmp_path / "bom.toml"
    path.write_bytes(b'\xef\xbb\xbfname = "bom"\n')
    assert load_scenario(path).name == "bom"
    assert loads_scenario('\ufeffname = "bom"\n').name == "bom"


def test_empty_key_is_named_as_such():
    err = rejected('name = "a"\n"" = 1\n')
    assert 'empty key ""' in str(err)
    err = rejected('name = "a"\n[sim]\n"" = 1\n')
    assert err.key == "sim" and 'empty key ""' in str(err)


@pytest.mark.parametrize("char", ["\x1b", "\x07", "\r", "\n", "\t"])
def test_control_characters_in_name_are_refused_naming_the_key(char):
    escaped = {"\n": "\\n", "\r": "\\r", "\t": "\\t"}.get(char, f"\\u{ord(char):04x}")
    err = rejected(f'name = "fire{escaped}one"\n')
    assert err.key == "name" and "control character" in str(err)


# ---------------------------------------------------------------- defect 3: counts and cost

def test_listed_starts_of_many_robots_are_checked_in_near_linear_time():
    n = 10_000
    side = 100
    xs, ys = np.meshgrid(np.linspace(-0.99, 0.99, side), np.linspace(-0.99, 0.99, side))
    pos = np.column_stack([xs.ravel(), ys.ravel()]).tolist()
    doc = {"name": "swarm", "robots": {"count": n, "battery": [50.0] * n, "positions": pos,
                                        "radius": 0.004},
           "trees": [{"center": [pos[4321][0] + 0.004, pos[4321][1]], "radius": 0.001}]}
    start = time.process_time()
    with pytest.raises(InvalidScenario) as info:
        parse(doc)
    # The pairwise loop took 195 s here; the k-d tree takes well under a second.
    assert time.process_time() - start < 20
    assert info.value.key == "robots.positions[4321]"
    assert "overlaps or touches trees[0]" in str(info.value)


def test_tree_and_fire_counts_are_capped(monkeypatch):
    monkeypatch.setattr(limits, "MAX_TREES", 3)
    monkeypatch.setattr(limits, "MAX_FIRES", 1)
    trees = [{"center": [0.1 * k, 0.5]} for k in range(4)]
    with pytest.raises(InvalidScenario) as info:
        parse({"name": "t", "trees": trees})
    assert info.value.key == "trees" and "MAX_TREES" in str(info.value)
    with pytest.raises(InvalidScenario) as info:
        parse({"name": "t", "fires": [{"center": [0.0, 0.0]}] * 2})
    assert info.value.key == "fires" and "MAX_FIRES" in str(info.value)


def test_robot_count_cap_is_the_limits_constant():
    err = rejected(f'name = "a"\n[robots]\ncount = {limits.MAX_ROBOTS + 1}\n')
    assert err.key == "robots.count"


def test_arena_capacity_is_an_upper_bound_on_a_hexagonal_packing():
    # A hexagonal packing of discs of radius 0.05 in the unit arena must fit under the bound.
    r, d = 0.05, 0.1 + 1e-9
    pts = [(x, y) for row, y in enumerate(np.arange(-1 + r, 1 - r + 1e-12, d * 3**0.5 / 2))
           for x in np.arange(-1 + r + (d / 2) * (row % 2), 1 - r + 1e-12, d)]
    assert len(pts) <= limits.arena_capacity((-1.0, 1.0, -1.0, 1.0), r)


# ---------------------------------------------------------------- defect 5: memory budget

def test_sim_budget_refuses_robots_times_steps_unless_forced():
    with pytest.raises(InvalidScenario) as info:
        limits.check_sim_budget(robots=10_000, steps=10_000_000, repellers=0, fires=1,
                                record=False)
    assert "SIM_WORK_BUDGET" in str(info.value) and "--force" in str(info.value)
    with pytest.raises(InvalidScenario) as info:
        limits.check_sim_budget(robots=100, steps=10_000_000, repellers=0, fires=1)
    assert "SIM_MEMORY_BUDGET_BYTES" in str(info.value)
    with limits.forced():
        limits.check_sim_budget(robots=10_000, steps=10_000_000, repellers=0, fires=1)
    limits.check_sim_budget(robots=5, steps=3000, repellers=2, fires=3)


def test_simulate_refuses_over_budget_before_allocating():
    from apfcheck.sim import simulate

    s = parse({"name": "long", "robots": {"count": 100, "battery": [50.0] * 100,
                                          "radius": 0.01},
               "sim": {"steps": 10_000_000}})
    with pytest.raises(InvalidScenario) as info:
        simulate(s, record=True)  # before the check: MemoryError or a very long run
    assert "SIM_MEMORY_BUDGET_BYTES" in str(info.value)


def test_verify_budget_refuses_many_repellers_unless_forced():
    trees = [{"center": [-0.9 + 0.0085 * k, 0.5], "radius": 0.001}
             for k in range(limits.MAX_VERIFY_REPELLERS + 1)]
    s = parse({"name": "forest", "trees": trees})
    with pytest.raises(InvalidScenario) as info:
        limits.check_verify_budget(s)
    assert "MAX_VERIFY_REPELLERS" in str(info.value) and "--force" in str(info.value)
    with limits.forced():
        limits.check_verify_budget(s)


# ---------------------------------------------------------------- defect 10: a start on a pole

def _on_pole_doc(distance: str) -> dict:
    # Binary-exact radii: the centre 0.125 from the tree's gives a gap of exactly 0.
    return {"name": "pole", "potential": {"distance": distance},
            "trees": [{"center": [0.0, 0.0], "radius": 0.0625}],
            "robots": {"count": 1, "battery": [80.0], "positions": [[0.125, 0.0]],
                       "radius": 0.0625}}


@pytest.mark.parametrize("distance", ["surface", "center"])
def test_start_touching_a_tree_is_rejected(distance):
    with pytest.raises(InvalidScenario) as info:
        parse(_on_pole_doc(distance))
    assert info.value.key == "robots.positions[0]"
    assert "touches trees[0] (gap 0)" in str(info.value)


def test_starts_touching_each_other_are_rejected():
    doc = {"name": "pair", "robots": {"count": 2, "battery": [80.0, 80.0], "radius": 0.0625,
                                      "positions": [[0.0, 0.0], [0.125, 0.0]]}}
    with pytest.raises(InvalidScenario) as info:
        parse(doc)
    assert info.value.key == "robots.positions[1]" and "touches robot 0" in str(info.value)


def test_sampled_starts_never_touch():
    s = load_scenario("paper")
    p = initial_positions(s)
    d = np.sqrt(((p[:, None] - p[None]) ** 2).sum(-1)) + np.eye(len(p)) * 9
    assert (d > 2 * s.robots.radius).all()


def test_apf_force_on_a_pole_is_nan_not_zero_division():
    doc = _on_pole_doc("surface")
    doc["robots"]["positions"] = [[0.5, 0.5]]
    s = parse(doc)
    f = apf_force(s, [[0.125, 0.0]], [[0.5, 0.5]])  # bare ZeroDivisionError before
    assert np.isnan(f).all()
    assert np.isfinite(apf_force(s, [[0.2, 0.0]], [[0.5, 0.5]])).all()


def test_many_robots_on_one_point_are_rejected_without_building_all_pairs():
    n = 10_000
    doc = {"name": "pile", "robots": {"count": n, "battery": [50.0] * n, "radius": 0.001,
                                      "positions": [[0.2, 0.3]] * n}}
    start = time.process_time()
    with pytest.raises(InvalidScenario) as info:
        parse(doc)
    assert time.process_time() - start < 20  # all 5e7 pairs would take minutes and GBs
    assert info.value.key == "robots.positions[1]" and "touches robot 0" in str(info.value)


def _brute_force_fault(s, starts):
    """The start check as a plain double loop: first robot at fault, arena, trees, robots."""
    r = s.robots.radius
    # Listed starts may use the box of arena.bounds and checks.bounds.
    ax0, ax1, ay0, ay1 = s.arena.bounds
    cx0, cx1, cy0, cy1 = s.checks.bounds
    room = Arena((min(ax0, cx0), max(ax1, cx1), min(ay0, cy0), max(ay1, cy1)))
    for i, p in enumerate(starts):
        if not room.contains((p[0], p[1]), margin=r):
            return i, "arena"
        for j, t in enumerate(s.trees):
            if np.hypot(*(p - np.asarray(t.center))) - t.radius - r <= 0:
                return i, f"trees[{j}]"
        for j in range(i):
            if np.hypot(*(p - starts[j])) - 2 * r <= 0:
                return i, f"robot {j}"
    return None


def test_fast_start_check_names_what_the_double_loop_names():
    seen = set()
    for seed in range(8):
        rng = np.random.default_rng(seed)
        n, m = 200, 100  # over the small-input threshold: the k-d tree path
        # Seeds 0-1 may place bodies outside the arena; the others test trees and robots.
        span = 1.02 if seed < 2 else 0.99
        starts = rng.uniform(-span, span, size=(n, 2)).round(3)
        trees = [{"center": c, "radius": float(rad)} for c, rad in
                 zip(rng.uniform(-0.9, 0.9, size=(m, 2)).round(3).tolist(),
                     rng.uniform(0.001, 0.01, size=m), strict=True)]
        robots = {"count": n, "battery": [50.0] * n, "radius": 0.004}
        s = parse({"name": "r", "trees": trees, "robots": robots})
        expected = _brute_force_fault(s, starts)
        try:
            parse({"name": "r", "trees": trees,
                   "robots": robots | {"positions": starts.tolist()}})
            got = None
        except InvalidScenario as err:
            index = int(err.key.split("[")[1].rstrip("]"))
            what = ("arena" if "arena.bounds" in str(err) else
                    str(err).split("touches ")[1].split(" (gap")[0])
            got = (index, what)
        assert got == expected, seed
        seen.add(None if expected is None else expected[1].split("[")[0].split(" ")[0])
    assert {"arena", "trees", "robot"} <= seen
