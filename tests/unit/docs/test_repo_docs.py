"""The repository documents itself: no pointer to documents outside it, every local link in the
README and docs/ resolves, and the CLI help names the debugging switch."""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

from apfcheck.cli import run

ROOT = Path(__file__).resolve().parents[3]


def _tracked_text_files() -> list[Path]:
    out = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True,
                         check=True).stdout.split()
    files = [ROOT / p for p in out if p.endswith((".py", ".md", ".toml", ".j2", ".json", ".txt"))]
    # reports/ is generated output, regenerated from the claims' own text.
    return [f for f in files if f.is_file() and not f.relative_to(ROOT).parts[0] == "reports"]


def test_nothing_cites_documents_that_are_not_in_the_repository():
    needles = ("DESIGN" + ".md", "REFERENCE" + ".md", "/work/" + "shared")
    offenders = [f"{f.relative_to(ROOT)}: {n}" for f in _tracked_text_files()
                 for n in needles if n in f.read_text(encoding="utf-8", errors="replace")]
    assert not offenders, offenders


def test_local_links_in_readme_and_docs_resolve():
    pages = [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]
    broken = []
    for page in pages:
        for target in re.findall(r"\]\(([^)#]+)(?:#[^)]*)?\)", page.read_text(encoding="utf-8")):
            if "://" in target:
                continue
            if not (page.parent / target).exists():
                broken.append(f"{page.relative_to(ROOT)} -> {target}")
    assert not broken, broken


def test_readme_points_at_every_doc():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    for doc in ("scenario.md", "claims.md", "json.md", "paper-vs-code.md"):
        assert f"docs/{doc}" in readme, doc


def test_help_and_readme_name_apfcheck_debug(capsys):
    assert run(["--help"]) == 0
    assert "APFCHECK_DEBUG=1" in " ".join(capsys.readouterr().out.split())
    assert "APFCHECK_DEBUG=1" in (ROOT / "README.md").read_text(encoding="utf-8")


def test_readme_states_the_expression_bounds_the_code_enforces():
    from apfcheck import expr

    text = (ROOT / "README.md").read_text(encoding="utf-8")
    section = text.split("### Safe expressions", 1)[1].split("\n## ", 1)[0]
    assert expr.MAX_CONSTANT == 10**18 and "below 10^18" in section
    assert f"at most {expr.MAX_MINMAX_OPERANDS} operands" in section
    assert f"at most {expr.MAX_SWITCHES} switches" in section
    assert f"nest at most {expr.MAX_TOWER} deep" in section
    assert f"at most {expr.MAX_WORK:,} terms" in section
    assert f"+-{expr._MAX_EXP_ARGUMENT}" in section
