"""The key declarations on the model: the docs tables, the annotated notes and the tracing table
are generated from them, and each key's provenance agrees with the ``paper`` preset's census."""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

import pytest

from apfcheck.annotate import key_notes
from apfcheck.scenario import load_scenario, model, schema
from apfcheck.scenario.census import census
from apfcheck.scenario.tracing import _SECTIONS

DOC = Path(__file__).resolve().parents[3] / "docs" / "scenario.md"


def test_the_docs_tables_are_the_generated_ones():
    text = DOC.read_text(encoding="utf-8")
    assert schema.render_doc(text) == text, (
        "docs/scenario.md's key tables differ from the declarations on the model: run "
        "`python -m apfcheck.scenario.schema docs/scenario.md`")


def test_every_declared_key_has_a_row_and_every_row_a_declaration():
    rows = set(re.findall(r"^\| `([A-Za-z0-9_.\[\]]+)` \|", DOC.read_text("utf-8"), re.M))
    assert rows == set(schema.declared())


def test_the_annotated_notes_come_from_the_declarations_not_the_file():
    notes = key_notes()
    assert set(notes) == set(schema.declared())
    assert notes["potential.k_att"] == {"type": "number", "unit": "1/time", "range": "> 0",
                                        "default": "`1.0`", "meaning": "Attractive gain."}


def test_every_field_of_a_toml_table_is_declared():
    # A field without a declaration would have no row, no note and no converter.
    for _, classes in schema.GROUPS:
        for cls, _prefix in classes:
            for f in dataclasses.fields(cls):
                if cls is model.Scenario and f.name not in ("name", "description"):
                    continue  # tables and arrays of tables, declared on their own classes
                assert "key" in f.metadata, f"{cls.__name__}.{f.name} has no key(...) declaration"


def test_the_tracing_table_is_the_models():
    assert _SECTIONS == {**{c: n for n, c in model.SECTIONS.items()},
                         model.Tree: "trees", model.Fire: "fires"}


_PROVENANCE = re.compile(r"§\S.*|assumption [a-z0-9][a-z0-9._-]*|file|unsourced")


@pytest.mark.parametrize("dotted", sorted(schema.declared()))
def test_provenance_is_a_source_an_assumption_file_or_unsourced(dotted):
    assert _PROVENANCE.fullmatch(schema.declared()[dotted].provenance), dotted


def test_provenance_agrees_with_the_paper_presets_census():
    declared = schema.declared()
    for row in census(load_scenario("paper")).rows:
        keys = ([k for k in declared if k.startswith(f"{row.key}[].")]
                if row.key in model.LAYOUT else [row.key])
        assert keys, row.key
        for k in keys:
            got = declared[k]
            if row.kind == "text":
                assert got.source == row.by.split(" ", 1)[1], (k, got.provenance, row.by)
            else:
                assert row.kind == "assumption" and got.assumption == row.by.split(" ", 1)[1], (
                    k, got.provenance, row.by)


def test_every_census_key_is_declared_and_model_values_are_not_file_keys():
    declared = schema.declared()
    for key in model.scenario_keys():
        keys = [k for k in declared if k == key or k.startswith(f"{key}[].")]
        assert keys, key
        assert all(declared[k].provenance != "file" for k in keys), key


def test_converters_are_declared_where_the_parser_reads_plain_values():
    from apfcheck.errors import InvalidScenario

    for dotted, k in schema.declared().items():
        if k.convert is None:
            continue
        with pytest.raises(InvalidScenario) as err:
            k.convert(object(), dotted)
        assert err.value.key.startswith(dotted), dotted


def test_the_provenance_table_covers_every_census_key():
    table = schema.provenance()
    assert set(table) == set(model.scenario_keys())
    counted = census(load_scenario("paper")).counts()
    by_text = sum(1 for v in table.values() if v.startswith("§"))
    by_assumption = sum(1 for v in table.values() if v.startswith("assumption "))
    assert (by_text, by_assumption) == (counted["text"], counted["assumption"])
