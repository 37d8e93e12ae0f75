"""Fuzzing the scenario reader: whatever the input, only InvalidScenario may escape.

Three generators, from unstructured to structured: arbitrary text, byte-level edits of a preset
file, and documents that are the ``paper`` preset with values replaced, keys deleted and keys
added. Whenever a fuzzed document does load, it must round-trip through ``dumps_scenario``.
"""

import copy
import re
import tempfile
import tomllib
from dataclasses import fields
from importlib import resources
from pathlib import Path

import tomli_w
from hypothesis import event, given, settings
from hypothesis import strategies as st

from apfcheck.errors import InvalidScenario
from apfcheck.scenario import dumps_scenario, limits, load_scenario, loads_scenario, mutations
from apfcheck.scenario import model as scenario_model

PRESET_TEXT = {
    name: resources.files("apfcheck.scenario").joinpath(f"presets/{name}.toml").read_text(
        encoding="utf-8")
    for name in ("paper", "paper-code")
}
PAPER_DOC = tomllib.loads(PRESET_TEXT["paper"])
TOP_KEYS = {f.name for f in fields(scenario_model.Scenario)}


def check_error(err: InvalidScenario) -> None:
    """The error contract that holds for every input: a key, a detail, one line."""
    assert isinstance(err.key, str) and isinstance(err.detail, str)
    assert err.detail
    assert "\n" not in str(err)
    assert str(err) == (f"{err.key}: {err.detail}" if err.key else err.detail)


def load_or_reject(text: str) -> None:
    try:
        scenario = loads_scenario(text)
    except InvalidScenario as err:
        check_error(err)
        section = err.key.split(".")[0].split("[")[0]
        event(f"rejected at {section if section in TOP_KEYS else '<toml or unknown key>'}")
    else:
        event("loaded")
        assert loads_scenario(dumps_scenario(scenario)) == scenario


# ---------------------------------------------------------------- (a) arbitrary text

@given(st.one_of(
    st.text(),
    # Text over the preset's own alphabet is far more often TOML-shaped.
    st.text(alphabet=sorted(set(PRESET_TEXT["paper"]))),
))
def test_arbitrary_text_raises_only_invalid_scenario(text):
    load_or_reject(text)


# ---------------------------------------------------------------- (b) structured mutations

def value_paths(node, prefix=()):
    """Every path (tuple of keys and list indices) to a value below ``node``."""
    children = node.items() if isinstance(node, dict) else (
        enumerate(node) if isinstance(node, list) else ())
    for key, child in children:
        path = (*prefix, key)
        yield path
        yield from value_paths(child, path)


def table_paths(node, prefix=()):
    """Every path to a table (including the document itself, the empty path)."""
    if isinstance(node, dict):
        yield prefix
    children = node.items() if isinstance(node, dict) else (
        enumerate(node) if isinstance(node, list) else ())
    for key, child in children:
        yield from table_paths(child, (*prefix, key))


VALUE_PATHS = sorted(value_paths(PAPER_DOC), key=repr)
TABLE_PATHS = sorted(table_paths(PAPER_DOC), key=repr)

FIELD_NAMES = sorted({
    f.name
    for cls in (scenario_model.Scenario, scenario_model.Arena, scenario_model.Potential,
                scenario_model.Tree, scenario_model.Fire, scenario_model.Dock,
                scenario_model.Robots, scenario_model.Energy, scenario_model.FireRules,
                scenario_model.Sim, scenario_model.Checks)
    for f in fields(cls)
})
OPTIONS = sorted({*scenario_model.DISTANCE_MODES, *scenario_model.DYNAMICS,
                  *scenario_model.ALLOCATIONS, *scenario_model.FILTERS})

toml_scalars = st.one_of(
    st.integers(min_value=-3, max_value=10),
    st.integers(),
    st.sampled_from([10**400, -(10**400), 2**31, 2**32 - 1, 2**32, 2**63, 10_000, 10_001]),
    st.floats(),  # includes nan, inf and -inf
    st.floats(min_value=-1.5, max_value=1.5),
    st.sampled_from([0.0, -0.0, 1e-300, 1e300, 25.0, 100.0, 100.5]),
    st.booleans(),
    st.text(max_size=12),
    st.sampled_from([*OPTIONS, "", " "]),
    st.datetimes(),
    st.dates(),
    st.times(),
)
# Points near the arena are what the geometric cross-checks look at.
toml_points = st.lists(st.floats(min_value=-1.2, max_value=1.2), min_size=2, max_size=2)
toml_values = st.recursive(
    st.one_of(toml_scalars, toml_points),
    lambda inner: st.one_of(
        st.lists(inner, max_size=6),
        st.dictionaries(st.one_of(st.text(max_size=8), st.sampled_from(FIELD_NAMES)), inner,
                        max_size=4),
    ),
    max_leaves=12,
)
new_keys = st.one_of(st.sampled_from(FIELD_NAMES), st.text(max_size=10))

mutation = st.one_of(
    st.tuples(st.just("replace"), st.sampled_from(VALUE_PATHS), toml_values),
    st.tuples(st.just("delete"), st.sampled_from(VALUE_PATHS)),
    st.tuples(st.just("add"), st.sampled_from(TABLE_PATHS), new_keys, toml_values),
)


def lookup(doc, path):
    """The node at ``path``, or None once an earlier edit removed or replaced a step of it."""
    node = doc
    for step in path:
        if isinstance(node, dict) and step in node:
            node = node[step]
        elif isinstance(node, list) and isinstance(step, int) and step < len(node):
            node = node[step]
        else:
            return None
    return node


def apply_mutations(doc, mutations):
    doc = copy.deepcopy(doc)
    for op, path, *rest in mutations:
        if op == "add":
            table = lookup(doc, path)
            if isinstance(table, dict):
                table[rest[0]] = rest[1]
            continue
        if lookup(doc, path) is None:  # TOML has no null, so None means an edit removed it
            continue
        holder = lookup(doc, path[:-1])
        if op == "replace":
            holder[path[-1]] = rest[0]
        else:
            del holder[path[-1]]
    return doc


def test_mutation_paths_cover_the_preset():
    # The strategies above only reach what these lists hold.
    assert ("potential", "k_rep") in VALUE_PATHS
    assert ("trees", 1, "center", 0) in VALUE_PATHS
    assert ("robots", "battery", 4) in VALUE_PATHS
    assert () in TABLE_PATHS and ("fires", 2) in TABLE_PATHS


@given(st.lists(mutation, min_size=1, max_size=4))
def test_mutated_documents_raise_only_invalid_scenario(mutations):
    doc = apply_mutations(PAPER_DOC, mutations)
    load_or_reject(tomli_w.dumps(doc))


@given(st.sampled_from(VALUE_PATHS), toml_values)
def test_one_replaced_value_raises_only_invalid_scenario(path, value):
    doc = apply_mutations(PAPER_DOC, [("replace", path, value)])
    load_or_reject(tomli_w.dumps(doc))


# ---------------------------------------------------------------- (c) raw byte edits

toml_bytes = st.one_of(
    st.binary(min_size=1, max_size=3),
    st.sampled_from([b"[", b"]", b"=", b'"', b"'", b".", b",", b"#", b"\n", b"-", b"e",
                     b"0", b"9", b"{", b"}", b"nan", b"inf", b"\\", b"\xff", b"\xc3"]),
)


@st.composite
def edited_preset_bytes(draw):
    data = bytearray(PRESET_TEXT[draw(st.sampled_from(sorted(PRESET_TEXT)))].encode())
    for _ in range(draw(st.integers(min_value=1, max_value=5))):
        at = draw(st.integers(min_value=0, max_value=len(data)))
        if draw(st.booleans()) and at < len(data):
            del data[at:at + draw(st.integers(min_value=1, max_value=8))]
        else:
            data[at:at] = draw(toml_bytes)
    return bytes(data)


@given(edited_preset_bytes())
def test_edited_preset_bytes_raise_only_invalid_scenario(data):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "edited.toml"
        path.write_bytes(data)
        try:
            from_file = load_scenario(path)
        except InvalidScenario as err:
            check_error(err)
            from_file = None
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        assert from_file is None  # load_scenario must have rejected the file
        return
    load_or_reject(text)
    if from_file is not None:
        assert loads_scenario(dumps_scenario(from_file)) == from_file


# ---------------------------------------------------------------- (d) the adversarial classes
# The mutation classes of apfcheck.scenario.mutations: huge numbers, keys and headers
# 10^4-10^5 deep, 10^4-10^6 robots or trees, BOM, control characters, NaN/inf, wrong types,
# duplicate keys, truncations, random bytes and special files.  Whatever the file,
# load_scenario returns a Scenario or raises a one-line InvalidScenario that names a key or a
# line and column.

HEAVY = ("many_robots", "many_robots_listed", "many_trees")  # ~1-2 s to parse each
CHEAP = tuple(k for k in mutations.KINDS if k not in HEAVY)


def load_mutation(m):
    with tempfile.TemporaryDirectory() as tmp:
        path = mutations.materialize(m, Path(tmp))
        try:
            scenario = load_scenario(path)
        except InvalidScenario as err:
            check_error(err)
            assert err.key or re.search(r"line \d+, column \d+", str(err)), str(err)
            assert len(str(err)) < 1000
            event(f"{m.kind}: rejected")
            return
    event(f"{m.kind}: loaded")
    assert loads_scenario(dumps_scenario(scenario)) == scenario


@given(st.sampled_from(CHEAP), st.randoms(use_true_random=False))
def test_adversarial_files_raise_only_named_invalid_scenario(kind, rng):
    load_mutation(mutations.mutate(rng, kind))


@settings(max_examples=4)
@given(st.sampled_from(HEAVY), st.randoms(use_true_random=False))
def test_huge_teams_and_forests_raise_only_named_invalid_scenario(kind, rng):
    load_mutation(mutations.mutate(rng, kind))


def test_every_mutation_class_is_drawn():
    assert set(CHEAP) | set(HEAVY) == set(mutations.KINDS)
    assert "special_file" in CHEAP and "deep_header" in CHEAP and "huge_int" in CHEAP


# The pre-scan must never refuse valid TOML that is within the limits, whatever the strings,
# comments, arrays and inline tables hold.
nested_docs = st.recursive(
    st.dictionaries(st.text(max_size=12), st.one_of(toml_scalars, st.lists(toml_scalars,
                                                                            max_size=4)),
                    max_size=4),
    lambda inner: st.dictionaries(st.text(max_size=12), st.one_of(inner, st.lists(inner,
                                                                                   max_size=3)),
                                  max_size=3),
    max_leaves=20,
)


@given(nested_docs)
def test_prescan_accepts_valid_toml_within_the_limits(doc):
    text = tomli_w.dumps(doc)
    depth = max((len(line.split(".")) for line in text.splitlines() if line.startswith("[")),
                default=0)
    if depth > limits.MAX_KEY_PARTS // 2:  # quoted keys may hold dots; stay clearly inside
        return
    limits.prescan(text)
    tomllib.loads(text)
