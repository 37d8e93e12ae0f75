"""Whatever a sweep folder, a paving or a sweep cache entry holds, nothing in it gets through.

(a) Any text, put in any set of string fields (values and keys) of a sweep's ``sweep.json`` and
rows and of a paving, is either refused with one line or drawn with every character as text:
an HTML parser finds no element or attribute of it in the section's HTML, SVG or Markdown.
(b) The mutation classes of :mod:`apfcheck.sweep.mutations` (the fuzzer's sweep classes) end
as ``loaded``, ``rejected``, ``refused`` or ``accepted``, never in an exception, an injection,
or a forged cache entry accepted. (c) A sealed cache entry with any byte changed is refused,
or gives back exactly the record sealed.
"""

import json
import tempfile
from pathlib import Path

from hypothesis import event, example, given, settings
from hypothesis import strategies as st
from suite_helpers import prefix_string

from apfcheck.errors import InvalidArgument
from apfcheck.report.html import html_section
from apfcheck.report.markdown import markdown_section
from apfcheck.report.where import svg
from apfcheck.sweep import mutations
from apfcheck.sweep.mutations import MARKUP, find_injection
from apfcheck.sweep.run import open_cache_entry, seal_cache_entry
from apfcheck.sweep.where import load_where

MAN, ROWS = mutations.base_sweep()
PAVING = mutations.base_paving()
# (document, path, "value" | "key") for every string of the three documents.
SPOTS = ([("man", at, how) for at, how in mutations.string_paths(MAN)]
         + [(f"row{i}", at, how) for i, r in enumerate(ROWS)
            for at, how in mutations.string_paths(r)]
         + [("paving", at, how) for at, how in mutations.string_paths(PAVING)])
# Characters and fragments where injections live; arbitrary text covers the rest.
MARKUP_TEXT = st.one_of(
    st.sampled_from(MARKUP),
    st.lists(st.sampled_from(['"', "'", "<", ">", "&", "=", "/", " ", "apfinj", "apfinj-attr",
                              "on", "mouseover", "script", "svg", "title", "\n", "\x00"])
             | st.text(max_size=3), max_size=12).map("".join),
)


def _render(folder: Path) -> str:
    try:
        items = load_where(folder)
    except InvalidArgument as err:
        assert "\n" not in str(err) and len(str(err)) < 2000
        return "rejected"
    page = html_section(items)
    assert find_injection(page) == [], page
    for i, d in enumerate(items):
        assert find_injection(svg(d, uid=str(i + 1))) == []
    md = markdown_section([(d, "x.svg") for d in items])
    assert "<apfinj" not in md and "<script" not in md
    return "loaded"


@settings(max_examples=150)
@given(text=MARKUP_TEXT, spots=st.lists(st.sampled_from(SPOTS), min_size=1, max_size=6))
@example(text='" onmouseover="alert(1)', spots=[("paving", ("scenario",), "value")])
@example(text='"><apfinj apfinj-attr="1">', spots=[("man", ("base_scenario",), "value")])
def test_markup_in_any_string_fields_is_refused_or_stays_text(text, spots):
    import copy

    docs = {"man": copy.deepcopy(MAN), "paving": copy.deepcopy(PAVING),
            **{f"row{i}": copy.deepcopy(r) for i, r in enumerate(ROWS)}}
    # Values first, deeper keys before shallower ones, so every spot still leads somewhere.
    for name, at, how in sorted(set(spots), key=lambda s: (s[2] == "key", -len(s[1]))):
        prefix_string(docs[name], at, how, text)
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        table = docs["man"].get("table")
        name = table if table in ("sweep.parquet", "sweep.jsonl") else "sweep.jsonl"
        rows = [docs[f"row{i}"] for i in range(len(ROWS))]
        (folder / "sweep.json").write_text(json.dumps(docs["man"]), encoding="utf-8")
        if name == "sweep.parquet":
            from apfcheck.sweep.run import _write_table

            _write_table(folder / name, rows, list(dict.fromkeys(c for r in rows for c in r)))
        else:
            (folder / name).write_text("".join(json.dumps(r) + "\n" for r in rows),
                                       encoding="utf-8")
        (folder / "p.json").write_text(json.dumps(docs["paving"]), encoding="utf-8")
        event(_render(folder))


@given(kind=st.sampled_from(mutations.KINDS), rng=st.randoms(use_true_random=False))
def test_sweep_mutation_classes_end_in_a_named_refusal_or_a_clean_result(kind, rng):
    m = mutations.mutate(rng, kind)
    with tempfile.TemporaryDirectory() as tmp:
        outcome = mutations.exercise(m, mutations.materialize(m, Path(tmp)))
    event(f"{kind}: {outcome}")
    assert outcome in ("loaded", "rejected", "refused", "accepted"), (kind, outcome)


RECORD = {"status": "REFUTED", "robustness": "robust", "message": "a false minimum",
          "duration_s": 2.5, "corrected_status": "PROVED", "evidence.min_h": -0.25}


@given(position=st.integers(min_value=0), byte=st.integers(min_value=0, max_value=255))
@example(position=0, byte=ord("x"))
def test_a_sealed_entry_with_any_byte_changed_is_refused_or_unchanged(position, byte):
    key = "ab" * 32
    data = bytearray(seal_cache_entry(key, "claim:c", RECORD))
    position %= len(data)
    data[position] = byte
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / f"{key}.json"
        path.write_bytes(bytes(data))
        record, why = open_cache_entry(path, key, "claim:c")
    event("refused" if record is None else "accepted")
    assert (record is None and why is not None) or record == RECORD
