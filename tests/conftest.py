"""Shared test configuration: the Hypothesis profiles of :mod:`apfcheck.settings`.

``HYPOTHESIS_PROFILE`` picks ``quick``, ``ci`` (the default, derandomised) or ``deep``, so a
local run and CI draw the same examples unless asked otherwise.
"""

import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import settings

from apfcheck.settings import register_hypothesis_profiles

#: Bounds a hang, never a timing: far above what any run needs on a slow machine.
HANG_S = 3600

register_hypothesis_profiles()
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


ROOT = Path(__file__).resolve().parents[1]


def readme_verify_args() -> list[str]:
    """The arguments of the ``apfcheck verify`` in the README's first quick-start command."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    first = re.findall(r"```sh\n(.*?)```", section, flags=re.S)[0]
    command = first.split("apfcheck verify", 1)[1].split("&&", 1)[0]
    return shlex.split(command)


def readme_verify_command(out: Path) -> list[str]:
    """The README's ``apfcheck verify`` as a subprocess command, writing into ``out``."""
    args = readme_verify_args()
    at = args.index("--out")
    args[at:at + 2] = ["--out", str(out)]
    return [sys.executable, "-m", "apfcheck.cli", "verify", *args]


@pytest.fixture(scope="session")
def readme_verify():
    """:func:`readme_verify_command`, for tests that run the README's audit again."""
    return readme_verify_command


@pytest.fixture(scope="session")
def fresh_quick_audit(tmp_path_factory) -> Path:
    """One ``apfcheck verify`` per test session, with the README's own arguments but into a
    temporary folder, run as a user runs it; the browser test and the committed-report test
    both read it."""
    out = tmp_path_factory.getbasetemp() / "fresh-quick-audit"
    proc = subprocess.run(readme_verify_command(out), capture_output=True, text=True,
                          timeout=HANG_S, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    return out


@pytest.fixture(scope="session")
def paper():
    """The ``paper`` preset (a frozen scenario, so one serves the whole session)."""
    from apfcheck.scenario import load_scenario

    return load_scenario("paper")


# -- fixtures of the command-line tests -----------------------------------------------------
@pytest.fixture
def in_process_cluster(monkeypatch):
    """``apfcheck sweep`` on an in-process LocalCluster (one worker thread), not new processes."""
    distributed = pytest.importorskip("distributed")
    from apfcheck.sweep import commands

    cluster = distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                       dashboard_address=":0")
    monkeypatch.setattr(commands, "start_client",
                        lambda **_: (distributed.Client(cluster), None))
    yield cluster
    cluster.close()


@pytest.fixture
def write_claims(tmp_path):
    """``write_claims(text, folder="claims")``: a claims folder holding ``claim_demo.py``."""

    def write(text: str, folder: str = "claims"):
        path = tmp_path / folder
        path.mkdir()
        (path / "claim_demo.py").write_text(text)
        return path

    return write
