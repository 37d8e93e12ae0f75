"""The wheel ships every package: pyproject's explicit package list names each folder of
apfcheck/ that holds an __init__.py (a missing one made the installed CLI fail on import)."""

import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _setuptools():
    return tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["tool"][
        "setuptools"]


def test_every_package_under_apfcheck_is_in_the_wheel():
    found = {".".join(p.parent.relative_to(ROOT).parts)
             for p in (ROOT / "apfcheck").rglob("__init__.py")}
    listed = set(_setuptools()["packages"])
    assert found - listed == set(), "add these to [tool.setuptools] packages"
    # The claims ship as apfcheck.proofs, from the top-level proofs/ folder.
    assert listed - found == {"apfcheck.proofs"}
    assert _setuptools()["package-dir"]["apfcheck.proofs"] == "proofs"


def test_every_package_data_pattern_matches_files():
    for package, patterns in _setuptools()["package-data"].items():
        folder = ROOT.joinpath(*package.split("."))
        for pattern in patterns:
            assert list(folder.glob(pattern)), f"{package}: {pattern} matches nothing"
