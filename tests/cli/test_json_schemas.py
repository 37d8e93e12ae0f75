"""Real outputs validate against the JSON Schemas in docs/schemas/ (documented in docs/json.md).

Each schema is checked on documents the commands actually write: a small verify run, the
committed audit, an equilibria run and simulate runs (single integrator and unicycle with a
filter).  Broken documents must be rejected, so the schemas are not vacuous.
"""

from __future__ import annotations

import copy
import json
from pathlib import Path

import pytest

from apfcheck.cli import run

# jsonschema is in the [test] extra: `pip install -e '.[test]'`.
jsonschema = pytest.importorskip("jsonschema", reason="install the [test] extra")

ROOT = Path(__file__).resolve().parents[2]
SCHEMAS = ROOT / "docs" / "schemas"


def _validator(name: str):
    schema = json.loads((SCHEMAS / f"{name}.schema.json").read_text(encoding="utf-8"))
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


@pytest.fixture(scope="module")
def verify_report(tmp_path_factory) -> dict:
    out = tmp_path_factory.mktemp("verify")
    # No sensitivity pass: the committed audit (validated below) has the robustness shapes.
    assert run(["verify", "-s", "paper", "--claims-id", "eq7.repulsive-gradient",
                "--claims-id", "sim.*", "--sensitivity-runs", "0", "--format", "json",
                "--out", str(out)]) == 0
    return json.loads((out / "report.json").read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def equilibria_json(tmp_path_factory) -> dict:
    out = tmp_path_factory.mktemp("eq") / "eq.json"
    assert run(["equilibria", "--scenario", "paper-code", "--goal", "fire:2", "--json",
                str(out)]) == 0
    return json.loads(out.read_text(encoding="utf-8"))


def _simulate(tmp_path: Path, *args: str) -> dict:
    out = tmp_path / "sim.json"
    assert run(["simulate", *args, "--json", str(out)]) == 0
    return json.loads(out.read_text(encoding="utf-8"))


def test_small_verify_run_matches_the_report_schema(verify_report):
    _validator("report").validate(verify_report)
    statuses = {r["status"] for c in verify_report["claims"] for r in c["results"]}
    assert "REFUTED" in statuses  # witnesses and re-checks are exercised too
    assert all("not_applicable" in c for c in verify_report["claims"])


def test_committed_audit_matches_the_report_schema():
    committed = ROOT / "reports" / "paper" / "report.json"
    _validator("report").validate(json.loads(committed.read_text(encoding="utf-8")))


def test_equilibria_json_matches_its_schema(equilibria_json):
    _validator("equilibria").validate(equilibria_json)
    assert any("ring" in cp for cp in equilibria_json["critical_points"])


@pytest.mark.parametrize("args", [
    ("-s", "paper", "--steps", "60"),
    ("-s", "paper-code", "--steps", "40"),
])
def test_simulate_json_matches_its_schema(args, tmp_path):
    _validator("simulate").validate(_simulate(tmp_path, *args))


def test_simulate_json_with_depletion_matches_its_schema(tmp_path):
    path = tmp_path / "low.toml"
    path.write_text('name = "low"\n[robots]\ncount = 2\nbattery = [90.0, 0.1]\n'
                    "positions = [[-0.1, -0.6], [-0.8, 0.5]]\n[sim]\nsteps = 20\n")
    doc = _simulate(tmp_path, "-s", str(path))
    assert doc["depleted"]
    _validator("simulate").validate(doc)


def _broken(doc: dict, path: tuple, value=None, *, delete: bool = False) -> dict:
    out = copy.deepcopy(doc)
    node = out
    for key in path[:-1]:
        node = node[key]
    if delete:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return out


def test_schemas_reject_broken_documents(verify_report, equilibria_json, tmp_path):
    report = _validator("report")
    refuted = next((i, j) for i, c in enumerate(verify_report["claims"])
                   for j, r in enumerate(c["results"]) if r["status"] == "REFUTED")
    cases = [
        (report, _broken(verify_report, ("summary",), delete=True)),
        (report, _broken(verify_report, ("claims", 0, "results", 0, "status"), "MAYBE")),
        (report, _broken(verify_report, ("claims", refuted[0], "results", refuted[1],
                                         "witness"), None)),
        (_validator("equilibria"), _broken(equilibria_json, ("critical_points", 0, "type"),
                                           "valley")),
        (_validator("equilibria"), _broken(equilibria_json, ("complete",), "yes")),
    ]
    sim = _simulate(tmp_path, "-s", "paper", "--steps", "5")
    cases += [(_validator("simulate"), _broken(sim, ("monitors", "battery"), delete=True)),
              (_validator("simulate"), _broken(sim, ("robots", 0, "min_battery"), "low"))]
    for validator, doc in cases:
        assert not validator.is_valid(doc)
