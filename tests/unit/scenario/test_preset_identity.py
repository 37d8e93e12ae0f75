"""Preset identity comes from the loader (a preset loaded by name), never from a file's name."""

import dataclasses
import tomllib

import pytest

from apfcheck.errors import InvalidScenario
from apfcheck.scenario import PRESETS, dumps_scenario, load_scenario, loads_scenario


@pytest.mark.parametrize("name", PRESETS)
def test_a_preset_loaded_by_name_knows_it(name):
    s = load_scenario(name)
    assert (s.preset, s.source) == (name, None)


@pytest.mark.parametrize("name", PRESETS)
def test_a_file_with_the_preset_text_and_name_is_not_the_preset(name, tmp_path):
    path = tmp_path / f"{name}.toml"
    path.write_text(dumps_scenario(load_scenario(name)))
    s = load_scenario(str(path))
    assert s.name == name
    assert (s.preset, s.source) == (None, str(path))
    # Equal content compares equal; identity is not part of the content.
    assert s == load_scenario(name)


def test_identity_is_not_a_toml_key_and_is_never_written(tmp_path):
    with pytest.raises(InvalidScenario, match=r"^preset: unknown key"):
        loads_scenario('name = "mine"\npreset = "paper"\n')
    text = dumps_scenario(load_scenario("paper"))
    doc = tomllib.loads(text)  # ([[fixed]] entries have a `source` of their own)
    assert "preset" not in doc and "source" not in doc
    assert loads_scenario(text).preset is None


def test_a_modified_copy_is_not_the_preset():
    s = load_scenario("paper-code")
    assert dataclasses.replace(s, name="paper-code").preset is None
    with pytest.raises(ValueError, match="init=False"):
        dataclasses.replace(s, preset="paper")  # not settable through the constructor
