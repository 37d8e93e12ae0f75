"""End-to-end: gains and geometry at the edge of the double range (issue 19, item 5).

``k_att = 1e200`` froze every robot: the saturation took ``sqrt(ux*ux + uy*uy)``, the squares
overflowed, and ``u *= max_speed / inf`` made every velocity 0.  A saturated force must give
the same motion whatever its size.
"""

import json

import pytest

from apfcheck.cli import run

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
