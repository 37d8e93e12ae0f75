"""The potential-family keys and [[lyapunov]] tables: validation, defaults and round trip."""

import tomllib

import pytest

from apfcheck.errors import InvalidScenario
from apfcheck.potential._examples import FAMILY_KEYS_TOML, family_scenario
from apfcheck.scenario import dumps_scenario, load_scenario, loads_scenario

BASE = 'name = "x"\n[potential]\n'


@pytest.mark.parametrize("family", sorted(FAMILY_KEYS_TOML))
def test_every_family_round_trips(family):
    s = family_scenario(family)
    assert loads_scenario(dumps_scenario(s)) == s


def test_presets_dump_no_family_keys():
    # (The [[fixed]] entries quote the families the text fixes; the model's own tables don't.)
    for name in ("paper", "paper-code"):
        doc = tomllib.loads(dumps_scenario(load_scenario(name)))
        assert "attractive" not in doc["potential"] and "repulsive" not in doc["potential"]
        assert "lyapunov" not in doc


@pytest.mark.parametrize(("extra", "key", "words"), [
    ('repulsive = "magnetic"', "potential.repulsive", "expected one of"),
    ("n = 2", "potential.n", "only used with repulsive = 'ge-cui'"),
    ('repulsive = "exponential"\ngain = 1', "potential.length", "missing"),
    ('repulsive = "navigation-function"\nkappa = 2.5', "potential.kappa", "integer"),
    ('attractive = "quadratic-conic"', "potential.switch_distance", "missing"),
    ('attractive = "conic"\nswitch_distance = 0.2', "potential.switch_distance", "only used"),
    ('repulsive = "ge-cui"\nn = -1', "potential.n", "> 0"),
    ('repulsive = "expression"\nexpression = 3', "potential.expression",
     "expected an expression string"),
])
def test_bad_family_keys_name_the_key(extra, key, words):
    with pytest.raises(InvalidScenario) as info:
        loads_scenario(BASE + extra + "\n")
    assert info.value.key == key
    assert words in str(info.value)


@pytest.mark.parametrize(("table", "key"), [
    ('[[lyapunov]]\nexpression = "U"\n', "lyapunov[0].id"),
    ('[[lyapunov]]\nid = "V"\n', "lyapunov[0].expression"),
    ('[[lyapunov]]\nid = "V"\nexpression = "U"\ndynamics = "car"\n', "lyapunov[0].dynamics"),
    ('[[lyapunov]]\nid = "V"\nexpression = "theta"\n', "lyapunov[0].expression"),
    ('[[lyapunov]]\nid = "V"\nexpression = "U"\nregion = [1, 0, 0, 1]\n', "lyapunov[0].region"),
    ('[[lyapunov]]\nid = "V"\nexpression = "U"\ncolour = 1\n', "lyapunov[0].colour"),
    ('[[lyapunov]]\nid = "V"\nexpression = "U"\n[[lyapunov]]\nid = "V"\nexpression = "U"\n',
     "lyapunov[1].id"),
])
def test_bad_lyapunov_tables_name_the_key(table, key):
    with pytest.raises(InvalidScenario) as info:
        loads_scenario('name = "x"\n' + table)
    assert info.value.key == key


def test_unicycle_candidates_may_use_theta():
    s = loads_scenario('name = "x"\n[[lyapunov]]\nid = "V"\nexpression = "U + (1 - cos(theta))"'
                       '\ndynamics = "unicycle"\n')
    assert s.lyapunov[0].dynamics == "unicycle"
    assert loads_scenario(dumps_scenario(s)) == s
