"""The robotarium engine's contract without running an episode: the optional extra, the
one-line errors, and what it refuses."""

from __future__ import annotations

import dataclasses
import os
import sys

import pytest

from apfcheck.cli import run
from apfcheck.errors import InvalidArgument
from apfcheck.scenario import load_scenario
from apfcheck.sim import simulate, with_overrides
from apfcheck.sim.robotarium_engine import rps_available


def _need_rps():
    # CI installs the test extra, which includes rps; there a missing rps is a failure, not a skip.
    if not rps_available():
        if os.environ.get("CI") == "true":
            pytest.fail("CI=true but rps is not installed: pip install -e '.[robotarium]'")
        pytest.skip("the Robotarium simulator (rps) is not installed")


@pytest.fixture
def without_rps(monkeypatch):
    # A None entry in sys.modules makes "import rps" raise ImportError.
    for name in [m for m in sys.modules if m == "rps" or m.startswith("rps.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "rps", None)


def test_missing_extra_is_a_one_line_error_naming_it(without_rps):
    with pytest.raises(InvalidArgument, match=r"apfcheck\[robotarium\]") as info:
        simulate(load_scenario("paper-code"), steps=1, engine="robotarium")
    assert "\n" not in str(info.value)


def test_missing_extra_exits_4_from_the_command_line(without_rps, capsys):
    code = run(["simulate", "--scenario", "paper-code", "--engine", "robotarium"])
    err = capsys.readouterr().err
    assert code == 4
    assert len(err.strip().splitlines()) == 1
    assert "apfcheck[robotarium]" in err


def test_unknown_engine_names_the_value():
    with pytest.raises(InvalidArgument, match="engine='warp'"):
        with_overrides(load_scenario("paper"), engine="warp")


def test_robotarium_engine_refuses_point_robots():
    _need_rps()
    with pytest.raises(InvalidArgument, match=r"robots\.dynamics"):
        simulate(load_scenario("paper"), steps=1, engine="robotarium")


def test_robotarium_engine_refuses_another_time_step():
    _need_rps()
    s = load_scenario("paper-code")
    s = dataclasses.replace(s, sim=dataclasses.replace(s.sim, dt=0.05))
    with pytest.raises(InvalidArgument, match=r"sim\.dt"):
        simulate(s, steps=1, engine="robotarium")
