"""``apfcheck equilibria --certificate FILE``: the certificate and the scenario it names are
written side by side, validate against the schema, and the stand-alone checker accepts them;
a bad path is refused before any work."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from apfcheck import checker
from apfcheck.cli import run

jsonschema = pytest.importorskip("jsonschema", reason="install the [test] extra")
SCHEMA = Path(__file__).resolve().parents[2] / "docs" / "schemas" / "certificate-1.schema.json"


def test_equilibria_writes_a_certificate_the_checker_accepts(tmp_path, capsys):
    cert = tmp_path / "cert.json"
    assert run(["equilibria", "-s", "paper", "--goal", "dock", "--certificate", str(cert)]) == 0
    out = capsys.readouterr().out
    beside = tmp_path / "cert.scenario.toml"
    assert f"certificate: {cert} (" in out and str(beside) in out
    doc = json.loads(cert.read_text(encoding="utf-8"))
    schema = json.loads(SCHEMA.read_text(encoding="utf-8"))
    jsonschema.Draft202012Validator.check_schema(schema)
    jsonschema.Draft202012Validator(schema).validate(doc)
    proc = subprocess.run([sys.executable, "-I", "-S", checker.__file__, str(cert), str(beside)],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0 and proc.stdout.startswith("valid: 3 critical points"), \
        proc.stdout + proc.stderr


def test_a_ring_listing_writes_a_certificate_the_checker_accepts(tmp_path, capsys):
    cert = tmp_path / "ring.json"
    assert run(["equilibria", "-s", "paper-code", "--goal", "fire:1",
                "--certificate", str(cert)]) == 0
    assert "ring leaves" in capsys.readouterr().out
    schema = json.loads(SCHEMA.read_text(encoding="utf-8"))
    jsonschema.Draft202012Validator(schema).validate(json.loads(cert.read_text(encoding="utf-8")))
    proc = subprocess.run([sys.executable, "-I", "-S", checker.__file__, str(cert),
                           str(tmp_path / "ring.scenario.toml")],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0 and "and a ring of minimum points" in proc.stdout, proc.stdout


def test_a_certificate_path_in_a_missing_folder_is_refused_up_front(tmp_path, capsys):
    bad = tmp_path / "no" / "cert.json"
    assert run(["equilibria", "-s", "paper", "--goal", "dock", "--certificate", str(bad)]) == 4
    err = capsys.readouterr().err
    assert "certificate: no such directory" in err and "Traceback" not in err
