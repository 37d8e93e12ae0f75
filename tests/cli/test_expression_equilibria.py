"""The Khatib law written by hand with `max` certifies the same points as `repulsive = "khatib"`.

`0.5*k_rep*max(1/rho - 1/rho0, 0)^2` is eq. (2) as a user would write it. `max` is lowered to
`Piecewise` (not to SymPy's distribution terms `Heaviside` and `DiracDelta`, which no compiled
Hessian can evaluate), whose switch the C^1 proof checks, so Krawczyk certifies the points as
for the built-in family.
"""

import math
import subprocess
import sys
from importlib import resources

import pytest

from apfcheck.equilibria import find_critical_points, scenario_goals
from apfcheck.scenario import load_scenario, loads_scenario

#: Bounds a hang, never a timing: far above what any run needs on a slow machine.
HANG_S = 3600

KHATIB_BY_HAND = "0.5*k_rep*max(1/rho - 1/rho0, 0)^2"


def _paper_text() -> str:
    return resources.files("apfcheck.scenario").joinpath("presets/paper.toml").read_text(
        encoding="utf-8")


def _by_hand_text() -> str:
    return _paper_text().replace(
        "[potential]", f'[potential]\nrepulsive = "expression"\nexpression = "{KHATIB_BY_HAND}"',
        1)


def _certified(report) -> list[tuple[str, float, float]]:
    return sorted((cp.type, cp.point[0], cp.point[1]) for cp in report.critical_points
                  if cp.certified)


def test_equilibria_cli_certifies_the_hand_written_khatib_law(tmp_path):
    path = tmp_path / "by_hand.toml"
    path.write_text(_by_hand_text(), encoding="utf-8")
    proc = subprocess.run([sys.executable, "-m", "apfcheck.cli", "equilibria", "-s", str(path),
                           "--goal", "dock"], capture_output=True, text=True, timeout=HANG_S)
    assert proc.returncode == 0, proc.stdout[-2000:] + proc.stderr
    assert "DiracDelta" not in proc.stdout + proc.stderr
    rows = [line for line in proc.stdout.splitlines() if "yes" in line]
    assert sum("saddle" in r for r in rows) == 2 and sum("minimum" in r for r in rows) == 1


@pytest.fixture(scope="module")
def scenarios():
    return load_scenario("paper"), loads_scenario(_by_hand_text())


@pytest.mark.parametrize("goal", [spec for spec, _ in scenario_goals(load_scenario("paper"))])
def test_same_certified_points_as_the_builtin_khatib_family(scenarios, goal):
    builtin, by_hand = scenarios
    where = dict(scenario_goals(builtin))[goal]
    expected = _certified(find_critical_points(builtin, where, revalidate=False))
    got = _certified(find_critical_points(by_hand, where, revalidate=False))
    assert expected, "the built-in family certifies the goal and the saddles"
    assert [t for t, _, _ in got] == [t for t, _, _ in expected]
    for (_, x, y), (_, ex, ey) in zip(got, expected, strict=True):
        assert math.isclose(x, ex, abs_tol=1e-9) and math.isclose(y, ey, abs_tol=1e-9)
