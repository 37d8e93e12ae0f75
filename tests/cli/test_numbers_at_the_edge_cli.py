"""End-to-end: numbers at the edge.

``k_att = 1e200`` froze every robot: the saturation took ``sqrt(ux*ux + uy*uy)``, the squares
overflowed, and ``u *= max_speed / inf`` made every velocity 0.  A saturated force must give
the same motion whatever its size.  And a run whose memory the budget underestimated must be
refused before it allocates.
"""

import json
import subprocess
import sys

import pytest

from apfcheck.cli import run

#: Bounds a hang, never a timing: far above what any run needs on a slow machine.
HANG_S = 3600

SCENARIO = """name = "gain-{k_att}"
[potential]
k_att = {k_att}
[[fires]]
center = [0.5, 0.5]
[robots]
count = 2
battery = [90.0, 80.0]
positions = [[-0.5, -0.5], [-0.5, 0.5]]
[sim]
steps = 4
"""


def _summary(tmp_path, k_att: str) -> dict:
    path = tmp_path / f"gain-{k_att}.toml"
    path.write_text(SCENARIO.format(k_att=k_att))
    out = tmp_path / f"gain-{k_att}.json"
    assert run(["simulate", "--scenario", str(path), "--json", str(out)]) == 0
    return json.loads(out.read_text())


def test_huge_attraction_gain_moves_the_robots_like_any_saturated_gain(tmp_path):
    huge, big = _summary(tmp_path, "1e200"), _summary(tmp_path, "1e6")
    # Both forces are far above max_speed, so both robots run at max_speed towards the fire.
    assert big["min_robot_distance"] < 0.9  # they start 1.0 apart and converge
    assert huge["min_robot_distance"] == pytest.approx(big["min_robot_distance"], rel=1e-12)
    assert huge["min_barrier"] == pytest.approx(big["min_barrier"], rel=1e-12)
    assert huge["non_finite_forces"] == []


def test_a_robotarium_filter_too_big_for_memory_is_refused_before_allocating(tmp_path):
    # The memory estimate counts the compiled QP's work arrays (8 M^2 bytes for
    # M = N (N - 1) / 2 rows: 3.2 GB at 200 robots), so such a run is refused.
    n = 200
    path = tmp_path / "qp.toml"
    path.write_text(f'name = "qp"\n[arena]\nbounds = [-4.0, 4.0, -4.0, 4.0]\n[[fires]]\n'
                    f'center = [3.0, 3.0]\n[robots]\ncount = {n}\n'
                    f'battery = [{", ".join(["90.0"] * n)}]\n'
                    '[sim]\nsteps = 10\nfilter = "robotarium"\n')
    proc = subprocess.run([sys.executable, "-m", "apfcheck.cli", "simulate", "--scenario",
                           str(path), "--json", str(tmp_path / "out.json")],
                          capture_output=True, text=True, timeout=HANG_S)
    assert proc.returncode == 4, proc.stderr
    (line,) = proc.stderr.strip().splitlines()
    assert line.startswith("apfcheck: error: sim.filter: 200 robots x 10 steps need about")
    assert "robotarium QP" in line and "SIM_MEMORY_BUDGET_BYTES" in line and "--force" in line
    assert not (tmp_path / "out.json").exists()
