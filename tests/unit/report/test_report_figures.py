"""Report figures: data from the subsystems when they exist, honest reasons when they do not.

The equilibria and simulator APIs are replaced by small fakes with exactly the documented
names and shapes, so these tests do not depend on (or wait for) the real subsystems.
"""

import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from apfcheck.claims import ClaimSpec, CollectedClaim, RecheckResult, Verdict, Witness, run_claims
from apfcheck.errors import InvalidArgument, SafetyTimeLimit
from apfcheck.potential import PotentialModel
from apfcheck.report.figures import FIGURE_KINDS, build_figures, clear_figure_cache, data
from apfcheck.scenario import dumps_scenario, load_scenario
from apfcheck.settings import get_profile


def fake_simulate(scenario, *, steps=None, seed=None, filter=None, record=True):
    t = scenario.sim.steps if steps is None else steps
    n, f = scenario.robots.count, len(scenario.fires)
    frac = np.linspace(0.0, 1.0, t + 1)[:, None, None]
    start = np.linspace(-0.6, 0.6, 2 * n).reshape(n, 2)
    positions = start[None] * (1 - frac)
    return SimpleNamespace(
        positions=positions,
        battery=np.tile(np.linspace(90, 20, t + 1)[:, None], (1, n)),
        fire_intensity=np.tile(np.linspace(1.0, 0.0, t + 1)[:, None], (1, f)),
        min_barrier=np.linspace(0.5, -0.1, t + 1),
        events=[],
        steps_requested=steps,
    )


def fake_find(scenario, goal, *, revalidate=True):
    return SimpleNamespace(complete=True, critical_points=[
        SimpleNamespace(point=np.array(goal), type="minimum", certified=True),
        SimpleNamespace(point=(0.1, 0.0), type="saddle", certified=True),
        SimpleNamespace(point=(0.3, 0.3), type="weird", certified=False),
    ])


def fake_basins(scenario, goal, *, n, report=None):
    x = np.linspace(-1, 1, n)
    labels = (np.add.outer(np.arange(n), np.arange(n)) % 3) - 1  # includes -1 (unlabelled)
    return SimpleNamespace(x=x, y=x, labels=labels, goal_fraction=0.75)


def use_apis(monkeypatch, **apis):
    """Make optional_api return the given fakes, and report every other API as absent."""
    calls = []

    def optional_api(module, name):
        calls.append(name)
        if name in apis:
            return apis[name]
        return data.Unavailable(f"{module} is not part of this build")

    monkeypatch.setattr(data, "optional_api", optional_api)
    return calls


@pytest.fixture(autouse=True)
def fresh_cache():
    clear_figure_cache()
    yield
    clear_figure_cache()


def tiny_audit(*, scenario="paper", verdict=None):
    scenarios = {scenario: load_scenario(scenario)}

    def check(ctx):
        return verdict(ctx) if verdict else Verdict.proved("trivially")

    claims = [CollectedClaim(ClaimSpec("demo.claim", "§0", "a statement", scenarios="any"),
                             check, Path("/p/claim_demo.py"), builtin=True)]
    return run_claims(claims, scenarios, get_profile("quick"))


def by_kind(figures, scenario="paper"):
    return {f.kind: f for f in figures.for_scenario(scenario)}


def test_missing_subsystems_leave_the_field_figures_and_say_why(monkeypatch):
    use_apis(monkeypatch)
    figures = by_kind(build_figures(tiny_audit(), grid=21, basin_grid=5))
    assert list(figures) == [kind for kind, _, _ in FIGURE_KINDS]
    for kind in ("vector-field", "contour", "surface"):
        assert figures[kind].svg is not None and figures[kind].unavailable is None
        assert "Critical points are not marked: apfcheck.equilibria is not part of this build" \
            in figures[kind].caption
    for kind in ("trajectories", "battery-fire", "barrier"):
        assert figures[kind].svg is None
        assert figures[kind].unavailable == "apfcheck.sim is not part of this build"
    assert figures["basins"].unavailable == (
        "apfcheck.equilibria.basins is not part of this build")


def test_every_figure_is_drawn_from_the_documented_apis(monkeypatch):
    use_apis(monkeypatch, simulate=fake_simulate, find_critical_points=fake_find,
             basins=fake_basins)
    figures = by_kind(build_figures(tiny_audit(), grid=21, basin_grid=7))
    missing = {k: f.unavailable for k, f in figures.items() if f.svg is None}
    assert missing == {}
    caption = figures["contour"].caption
    assert "Certified critical points marked by type: 1 minimum, 1 saddle." in caption
    assert "1 uncertified candidates are drawn hollow." in caption
    for f in figures.values():
        assert f.svg.lstrip().startswith("<?xml") and "<svg" in f.svg
        assert f.filename == f"paper-{f.kind}.svg"


def test_unknown_critical_point_types_become_undecided(monkeypatch):
    use_apis(monkeypatch, find_critical_points=fake_find)
    marks = data.critical_points(load_scenario("paper"), (-0.8, 0.5))
    assert [m.type for m in marks.points] == ["minimum", "saddle", "undecided"]
    assert marks.points[0].point == (-0.8, 0.5)
    assert marks.complete is True


def test_figures_are_byte_identical_when_regenerated(monkeypatch):
    use_apis(monkeypatch, simulate=fake_simulate, find_critical_points=fake_find,
             basins=fake_basins)
    audit = tiny_audit()
    first = build_figures(audit, grid=21, basin_grid=7).files()
    clear_figure_cache()
    second = build_figures(audit, grid=21, basin_grid=7).files()
    assert first == second and len(first) == len(FIGURE_KINDS)


def test_data_is_computed_once_per_scenario(monkeypatch):
    calls = use_apis(monkeypatch, simulate=fake_simulate)
    audit = tiny_audit()
    build_figures(audit, grid=21, basin_grid=5)
    build_figures(audit, grid=21, basin_grid=5)
    assert calls.count("simulate") == 1


def test_trajectory_counterexamples_are_replayed_from_their_own_toml(monkeypatch):
    seen = []

    def recording_simulate(scenario, **kwargs):
        seen.append((scenario.name, kwargs.get("steps")))
        return fake_simulate(scenario, **kwargs)

    use_apis(monkeypatch, simulate=recording_simulate)
    shrunk = dumps_scenario(load_scenario("paper")).replace('name = "paper"',
                                                            'name = "shrunk"', 1)

    def refuted(ctx):
        return Verdict.refuted("robots 1 and 2 collide", Witness(
            "trajectory", {"scenario_toml": shrunk, "step": 7, "robots": [0, 1]},
            recheck=lambda w: RecheckResult(True, "replay", "distance 0.01 < 0.11")))

    figures = build_figures(tiny_audit(verdict=refuted), grid=21, basin_grid=5)
    (cx,) = [f for f in figures if f.kind == "counterexample"]
    assert cx.claim_id == "demo.claim" and cx.scenario == "paper" and cx.svg is not None
    assert "up to step 7" in cx.caption
    assert ("shrunk", 7) in seen
    assert figures.for_claim("demo.claim", "paper") == (cx,)


def test_a_counterexample_whose_toml_does_not_load_says_so(monkeypatch):
    use_apis(monkeypatch, simulate=fake_simulate)

    def refuted(ctx):
        return Verdict.refuted("collide", Witness(
            "trajectory", {"scenario_toml": "name = 'x'\nbogus = 1\n", "step": 3, "robots": [0]},
            recheck=lambda w: RecheckResult(True, "replay", "ok")))

    figures = build_figures(tiny_audit(verdict=refuted), grid=21, basin_grid=5)
    (cx,) = [f for f in figures if f.kind == "counterexample"]
    assert cx.svg is None
    assert cx.unavailable.startswith("the witness's scenario TOML does not load")
    assert "bogus" in cx.unavailable


@pytest.mark.parametrize(
    "change, reason",
    [
        (lambda r: setattr(r, "positions", r.positions[:, :2]), "positions of shape"),
        (lambda r: setattr(r, "battery", r.battery[:-1]), "battery of shape"),
        (lambda r: setattr(r, "fire_intensity", r.fire_intensity[:, :1]),
         "fire_intensity of shape"),
        (lambda r: setattr(r, "min_barrier", r.min_barrier[:3]), "min_barrier of shape"),
    ],
)
def test_a_simulation_of_the_wrong_shape_is_not_drawn(monkeypatch, change, reason):
    def bent(scenario, **kwargs):
        result = fake_simulate(scenario, **kwargs)
        change(result)
        return result

    use_apis(monkeypatch, simulate=bent)
    out = data.sim_data(load_scenario("paper"), steps=10)
    assert isinstance(out, data.Unavailable) and reason in out.reason


def test_a_simulation_without_barrier_values_has_no_barrier_figure(monkeypatch):
    def no_barrier(scenario, **kwargs):
        result = fake_simulate(scenario, **kwargs)
        result.min_barrier = np.full_like(result.min_barrier, np.nan)
        return result

    use_apis(monkeypatch, simulate=no_barrier)
    figures = by_kind(build_figures(tiny_audit(), grid=21, basin_grid=5))
    assert figures["trajectories"].svg is not None
    assert figures["barrier"].unavailable == "the simulated run reported no barrier values"


def test_failing_and_slow_subsystems_become_reasons(monkeypatch):
    def boom(scenario, **kwargs):
        raise RuntimeError("solver\nexploded")

    finished = []

    def slow(scenario, goal, **kwargs):
        time.sleep(30)
        finished.append(goal)

    use_apis(monkeypatch, simulate=boom, find_critical_points=slow)
    assert data.sim_data(load_scenario("paper")).reason == \
        "simulate raised RuntimeError: solver exploded"
    # A figure never depends on the wall clock: past its safety limit no report is drawn.
    with pytest.raises(SafetyTimeLimit, match="find_critical_points stopped by the safety "
                       r"time limit of 0.2 s \(machine too slow or overloaded\)"):
        data.critical_points(load_scenario("paper"), (0.0, 0.0), timeout_s=0.2)
    # The limit interrupted the computation: it did not wait for it to end.
    assert finished == []


def test_figures_skip_the_50_digit_revalidation(monkeypatch):
    # A figure only draws the interval certification; the re-validation is the claims' cost.
    seen = {}

    def with_revalidate(scenario, goal, *, revalidate=True):
        seen["revalidate"] = revalidate
        return fake_find(scenario, goal)

    use_apis(monkeypatch, find_critical_points=with_revalidate)
    assert isinstance(data.critical_points(load_scenario("paper"), (0.0, 0.0)),
                      data.CriticalPoints)
    assert seen == {"revalidate": False}


def test_field_data_is_minus_the_compiled_gradient():
    scenario = load_scenario("paper-code")
    field = data.field_data(scenario, (-0.8, 0.5), n=21)
    numeric = PotentialModel.from_scenario(scenario).numpy
    j, i = 4, 15
    q = np.array([field.x[i], field.y[j]])
    assert field.free[j, i]
    np.testing.assert_allclose(field.force[j, i], -numeric.gradient(q, np.array([-0.8, 0.5])))
    np.testing.assert_allclose(field.U[j, i], numeric.value(q, np.array([-0.8, 0.5])))
    tx, ty = scenario.trees[0].center
    i0, j0 = np.abs(field.x - tx).argmin(), np.abs(field.y - ty).argmin()
    inside = np.hypot(field.x[i0] - tx, field.y[j0] - ty) <= scenario.trees[0].radius
    assert not inside or (not field.free[j0, i0] and np.isnan(field.U[j0, i0]))


def test_arguments_are_validated():
    with pytest.raises(InvalidArgument, match="n must be an int >= 5, got n=3"):
        data.field_data(load_scenario("paper"), (0, 0), n=3)
    with pytest.raises(InvalidArgument, match="goal must be two finite numbers"):
        data.field_data(load_scenario("paper"), (0, float("nan")))
    with pytest.raises(InvalidArgument, match="grid must be an int >= 5, got grid=2"):
        build_figures(tiny_audit(), grid=2)


def test_scenario_names_become_safe_unique_file_names(monkeypatch):
    import dataclasses

    use_apis(monkeypatch)
    evil = dataclasses.replace(load_scenario("paper"), name="<script>alert(1)</script>")
    claims = [CollectedClaim(ClaimSpec("demo.claim", "§0", "s", scenarios="any"),
                             lambda ctx: Verdict.proved("ok"), Path("/p/c.py"), builtin=True)]
    audit = run_claims(claims, {evil.name: evil}, get_profile("quick"))
    names = [f.filename for f in build_figures(audit, grid=21, basin_grid=5)]
    assert len(set(names)) == len(names)
    assert all(n.startswith("script-alert-1-script-") and n.endswith(".svg") for n in names)
    assert all("<" not in n and "/" not in n for n in names)


def test_real_simulator_traces_have_the_documented_shapes():
    simulate = data.optional_api("apfcheck.sim", "simulate")
    if isinstance(simulate, data.Unavailable):
        pytest.skip(f"the simulator is not in this build: {simulate.reason}")
    out = data.sim_data(load_scenario("paper"), steps=20)
    assert isinstance(out, data.SimData), out
    assert out.positions.shape == (21, 5, 2)
    assert out.battery.shape == (21, 5) and out.fire_intensity.shape == (21, 3)


def test_real_equilibria_figures_leave_float_parsing_alone():
    # codac computes with upward rounding; the report process must get round-to-nearest back.
    found, basins = data.equilibria_data(load_scenario("paper"), (-0.8, 0.5), basin_grid=9)
    assert float("0.09") == 9 / 100
    assert isinstance(found, data.CriticalPoints) and found.complete
    assert {p.type for p in found.points} == {"minimum", "saddle"}
    assert isinstance(basins, data.BasinData) and 0.9 <= basins.fraction_to_goal <= 1.0


def test_basins_reuse_the_critical_point_report_when_they_accept_it(monkeypatch):
    seen = {}

    def basins_with_report(scenario, goal, *, n, report=None):
        seen["report"] = report
        return fake_basins(scenario, goal, n=n)

    use_apis(monkeypatch, find_critical_points=fake_find, basins=basins_with_report)
    found, basins = data.equilibria_data(load_scenario("paper"), (-0.8, 0.5), basin_grid=7)
    assert isinstance(found, data.CriticalPoints) and isinstance(basins, data.BasinData)
    assert [cp.type for cp in seen["report"].critical_points] == ["minimum", "saddle", "weird"]
