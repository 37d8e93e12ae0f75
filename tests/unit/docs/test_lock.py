"""The environment lock: a fresh machine installs the versions the committed report was written
with, so the README's byte-for-byte promise does not break when a dependency releases."""

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
PIN = re.compile(r"^([A-Za-z0-9_.-]+)==([^\s;#]+)$")


def pins() -> dict[str, str]:
    out = {}
    for line in (ROOT / "constraints.txt").read_text(encoding="utf-8").splitlines():
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        match = PIN.match(line)
        assert match, f"constraints.txt: not an exact pin: {line!r}"
        out[re.sub(r"[-_.]+", "-", match[1]).lower()] = match[2]
    return out


def test_every_library_a_verdict_depends_on_is_pinned_exactly():
    from apfcheck.claims.runner import TRACKED_LIBRARIES

    locked = pins()
    for name in (*TRACKED_LIBRARIES, "numba", "llvmlite", "matplotlib", "dask", "distributed"):
        assert name in locked, f"constraints.txt does not pin {name}"


def test_the_committed_report_was_written_with_the_locked_versions():
    import json

    versions = json.loads((ROOT / "reports" / "paper" / "report.json").read_text("utf-8"))
    locked = pins()
    for name, version in versions["versions"].items():
        if name != "python":
            assert locked.get(name) == version, (name, version, locked.get(name))


def test_readme_and_ci_install_through_the_lock():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    quick = readme.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    commands = re.findall(r"```sh\n(.*?)```", quick, flags=re.S)
    assert len(commands) == 2
    assert all("pip install" in c and "-c constraints.txt" in c for c in commands)
    assert "-c constraints.txt" in (ROOT / ".ci" / "run").read_text(encoding="utf-8")
