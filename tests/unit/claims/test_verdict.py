"""Verdicts, witnesses and JSON conversion: each status carries what it must state."""

import json
from fractions import Fraction
from pathlib import Path

import numpy as np
import pytest
import sympy

from apfcheck.claims import (
    Corrected,
    RecheckResult,
    Status,
    Verdict,
    Witness,
    to_jsonable,
)
from apfcheck.errors import InvalidArgument


def expression_witness(**extra):
    return Witness("expression", {"lhs": "a", "rhs": "b", "difference": "a - b", **extra})


def test_status_values_are_their_names():
    assert [s.value for s in Status] == [
        "PROVED", "REFUTED", "NOT_REFUTED", "INCONCLUSIVE", "ERROR",
    ]
    assert Status("REFUTED") is Status.REFUTED
    assert json.dumps(Status.PROVED) == '"PROVED"'


def test_refuted_needs_a_witness():
    with pytest.raises(InvalidArgument, match="needs a witness"):
        Verdict(Status.REFUTED, "false")
    with pytest.raises(InvalidArgument, match="needs a witness"):
        Verdict.refuted("false", None)
    v = Verdict.refuted("false", expression_witness())
    assert v.status is Status.REFUTED
    assert v.witness.kind == "expression"


def test_not_refuted_states_its_budget():
    v = Verdict.not_refuted("no collision", budget={"samples": 10}, evidence={"margin": 0.1})
    assert v.evidence["search_budget"] == {"samples": 10}
    assert v.evidence["margin"] == 0.1
    with pytest.raises(InvalidArgument, match="search_budget"):
        Verdict.not_refuted("no collision", budget={})
    with pytest.raises(InvalidArgument, match="search_budget"):
        Verdict(Status.NOT_REFUTED, "no collision")


def test_inconclusive_states_its_reason():
    v = Verdict.inconclusive("IPOPT gave up", "max iterations")
    assert v.status is Status.INCONCLUSIVE
    assert v.evidence["reason"] == "max iterations"
    with pytest.raises(InvalidArgument, match="reason"):
        Verdict(Status.INCONCLUSIVE, "gave up")


def test_status_given_by_name_is_converted():
    assert Verdict("PROVED", "ok").status is Status.PROVED
    with pytest.raises(InvalidArgument, match="status must be one of"):
        Verdict("TRUE", "ok")


def test_message_must_be_text():
    with pytest.raises(InvalidArgument, match="message"):
        Verdict.proved("")


def test_evidence_is_copied_and_read_only():
    evidence = {"n": 1}
    v = Verdict.proved("ok", evidence=evidence)
    evidence["n"] = 2
    assert v.evidence["n"] == 1
    with pytest.raises(TypeError):
        v.evidence["n"] = 3


def test_evidence_must_be_jsonable():
    with pytest.raises(InvalidArgument, match=r"evidence\.bad: cannot convert object"):
        Verdict.proved("ok", evidence={"bad": object()})


def test_corrected_cannot_nest():
    inner = Corrected("weaker", Verdict.proved("holds"))
    v = Verdict.refuted("false", expression_witness(), corrected=inner)
    assert v.corrected.verdict.status is Status.PROVED
    with pytest.raises(InvalidArgument, match="further correction"):
        Corrected("weaker still", v)


@pytest.mark.parametrize(
    "kind, data",
    [
        ("critical_point", {"point": [0, 0], "goal": [1, 1], "type": "saddle"}),
        ("state", {}),
        ("trajectory", {"scenario_toml": "", "step": 3}),
        ("expression", {"lhs": "a", "rhs": "b"}),
        ("comparison", {}),
    ],
)
def test_witness_requires_fields_of_its_kind(kind, data):
    with pytest.raises(InvalidArgument, match="is missing"):
        Witness(kind, data)


def test_witness_rejects_unknown_kind_and_kind_key():
    with pytest.raises(InvalidArgument, match="kind must be one of"):
        Witness("hunch", {})
    with pytest.raises(InvalidArgument, match="must not contain 'kind'"):
        Witness("state", {"variables": {}, "kind": "x"})


def test_witness_recheck_is_not_part_of_equality_or_json():
    def recheck(w):
        return RecheckResult(True, "by hand", "")

    a = expression_witness()
    b = Witness("expression", dict(a.data), recheck=recheck)
    assert a == b
    assert "recheck" not in repr(b)
    assert b.to_json_dict() == {"kind": "expression", "lhs": "a", "rhs": "b", "difference": "a - b"}


def test_recheck_result_validates():
    with pytest.raises(InvalidArgument, match="ok must be a bool"):
        RecheckResult(1, "m", "")
    with pytest.raises(InvalidArgument, match="method"):
        RecheckResult(True, "", "")


def test_to_jsonable_converts_numeric_types():
    x = sympy.Symbol("x")
    converted = to_jsonable({
        "array": np.array([[1.0, 2.0]]),
        "int": np.int32(4),
        "bool": np.bool_(True),
        "tuple": (1, (2, 3)),
        "path": Path("a/b.toml"),
        "rational": sympy.Rational(1, 3),
        "integer": sympy.Integer(7),
        "float": sympy.Float("0.25"),
        "expr": x**2 - 1,
        "fraction": Fraction(2, 5),
        "nan": float("nan"),
        "neg_inf": np.float64("-inf"),
        "status": Status.REFUTED,
        "set": {3, 1},
    })
    assert converted == {
        "array": [[1.0, 2.0]],
        "int": 4,
        "bool": True,
        "tuple": [1, [2, 3]],
        "path": "a/b.toml",
        "rational": "1/3",
        "integer": 7,
        "float": 0.25,
        "expr": "x**2 - 1",
        "fraction": "2/5",
        "nan": "nan",
        "neg_inf": "-inf",
        "status": "REFUTED",
        "set": [1, 3],
    }
    assert type(converted["int"]) is int
    json.dumps(converted, allow_nan=False)


def test_to_jsonable_names_the_location_of_a_bad_value():
    with pytest.raises(InvalidArgument, match=r"witness\.data\.rows\[1\]: cannot convert"):
        Witness("comparison", {"rows": [{}, b"bytes"]})
