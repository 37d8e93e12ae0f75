"""``apfcheck region`` certifies the scenario's own potential, for every family, end to end."""

import json
from pathlib import Path

from apfcheck.cli import run

ROOT = Path(__file__).resolve().parents[2]
NAVIGATION = ROOT / "examples" / "navigation-function" / "scenario.toml"
ONE_TREE = (Path(__file__).parent / "data" / "one_tree.toml").read_text(encoding="utf-8")


def _paving(path):
    return json.loads(path.read_text(encoding="utf-8"))


def test_navigation_function_example_gets_proved_boxes_over_kappa(tmp_path, capsys):
    out = tmp_path / "nf.json"
    assert run(["region", "--scenario", str(NAVIGATION), "--param", "kappa=2:2.1", "--depth",
                "0", "--goal", "fire:1", "--no-refute", "--out", str(out)]) == 0
    p = _paving(out)
    assert p["params"] == ["kappa"] and p["base"] == {"kappa": 2.0}
    assert [b["status"] for b in p["boxes"]] == ["proved"]
    assert "proved 100.0%" in capsys.readouterr().out


def test_ge_cui_scenario_gets_proved_boxes(tmp_path):
    # The dock inside the tree's influence: Khatib's repulsion would leave a false minimum
    # outside the dock's ball; Ge-Cui's vanishes at the goal, and the region says so.
    scenario = tmp_path / "ge-cui.toml"
    scenario.write_text(ONE_TREE.replace("center = [0.8, 0.0]", "center = [0.17, 0.0]\n"
                                         "radius = 0.02")
                        + '[potential]\nrepulsive = "ge-cui"\nn = 2\n', encoding="utf-8")
    out = tmp_path / "p.json"
    assert run(["region", "--scenario", str(scenario), "--param", "k_rep=0.2:0.3",
                "--depth", "0", "--no-refute", "--out", str(out)]) == 0
    p = _paving(out)
    assert p["fractions"]["proved"] == 1.0
    assert all("1 pole discs" in b["detail"] for b in p["boxes"])


def test_a_parameter_the_family_does_not_use_exits_4(tmp_path, capsys):
    out = tmp_path / "p.json"
    code = run(["region", "--scenario", str(NAVIGATION), "--param", "k_rep=0.1:0.4",
                "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 4 and len(err.strip().splitlines()) == 1
    assert "param k_rep: potential.repulsive = 'navigation-function' does not use" in err
    assert not out.exists()
