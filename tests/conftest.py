"""Shared test configuration: the Hypothesis profiles of :mod:`apfcheck.settings`.

``HYPOTHESIS_PROFILE`` picks ``quick``, ``ci`` (the default, derandomised) or ``deep``, so a
local run and CI draw the same examples unless asked otherwise.
"""

import os
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import settings

from apfcheck.settings import register_hypothesis_profiles

register_hypothesis_profiles()
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


@pytest.fixture(scope="session")
def fresh_quick_audit(tmp_path_factory) -> Path:
    """One ``apfcheck verify --profile quick`` (HTML and JSON) per test session, run as a user
    runs it; the browser test and the committed-report test both read it."""
    out = tmp_path_factory.getbasetemp() / "fresh-quick-audit"
    proc = subprocess.run([sys.executable, "-m", "apfcheck.cli", "verify", "--profile",
                           "quick", "--out", str(out), "--format", "html,json"],
                          capture_output=True, text=True, timeout=900,
                          cwd=Path(__file__).resolve().parents[1])
    assert proc.returncode == 0, proc.stderr
    return out
