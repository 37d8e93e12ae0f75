"""The committed audit in reports/paper/ is current: the README's first command rewrites it
byte for byte, so after it ``git status --porcelain`` is empty.

A fresh run of the README's ``apfcheck verify`` (into a temporary folder) is compared with the
committed ``reports/paper/``: first verdict by verdict (claim, scenario, corrected statement),
which says plainly what changed, then file by file, byte for byte.  Reports hold no wall-clock
data unless ``--timings`` is given, and the same seed gives the same bytes.  When this fails,
regenerate and commit the report:

    apfcheck verify --out reports/paper
"""

import json
import re
import shlex
from pathlib import Path

import pytest

# Every test here reads the session's one quick audit: keep them on one xdist worker, so
# it is computed once.
pytestmark = pytest.mark.xdist_group("quick-audit")

ROOT = Path(__file__).resolve().parents[2]
COMMITTED = ROOT / "reports" / "paper"
REGENERATE = "apfcheck verify --out reports/paper"


def verdicts(report: dict) -> dict[tuple[str, str], tuple[str, str | None]]:
    """``{(claim id, scenario): (status, corrected status)}`` of a report.json document."""
    out = {}
    for claim in report["claims"]:
        for result in claim["results"]:
            corrected = result.get("corrected") or {}
            out[(claim["id"], result["scenario"])] = (result["status"], corrected.get("status"))
    return out


def differences(committed: dict, fresh: dict) -> list[str]:
    """Every verdict that differs, as one readable line each."""
    old, new = verdicts(committed), verdicts(fresh)
    lines = []
    for key in sorted(old.keys() | new.keys()):
        claim, scenario = key
        if key not in new:
            lines.append(f"{claim} @ {scenario}: committed {old[key][0]}, no longer produced")
        elif key not in old:
            lines.append(f"{claim} @ {scenario}: new result {new[key][0]}, not in the commit")
        elif old[key] != new[key]:
            lines.append(f"{claim} @ {scenario}: committed {_show(old[key])}, "
                         f"now {_show(new[key])}")
    if committed.get("profile") != fresh.get("profile"):
        lines.append(f"profile: committed {committed.get('profile')!r}, "
                     f"now {fresh.get('profile')!r}")
    return lines


def _show(verdict: tuple[str, str | None]) -> str:
    status, corrected = verdict
    return status if corrected is None else f"{status} (corrected: {corrected})"


def load_committed(folder: Path) -> dict:
    path = folder / "report.json"
    if not path.is_file():
        pytest.fail(f"the committed audit {path} is missing; generate it with "
                    f"`{REGENERATE}` and commit reports/paper/")
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except json.JSONDecodeError as exc:
        pytest.fail(f"{path} is not valid JSON ({exc}); regenerate it with `{REGENERATE}`")


@pytest.fixture(scope="module")
def fresh(fresh_quick_audit):
    report = fresh_quick_audit / "report.json"
    return json.loads(report.read_text(encoding="utf-8"))


def test_regenerating_the_committed_report_changes_no_verdict(fresh):
    committed = load_committed(COMMITTED)
    diff = differences(committed, fresh)
    assert not diff, (
        "reports/paper/ is stale: regenerating it changes these verdicts:\n  "
        + "\n  ".join(diff)
        + f"\nRegenerate with `{REGENERATE}` and commit reports/paper/."
    )


def test_the_committed_report_has_every_format():
    for name in ("report.md", "report.html", "report.json"):
        path = COMMITTED / name
        assert path.is_file(), f"{path} is missing; regenerate with `{REGENERATE}`"
    md = (COMMITTED / "report.md").read_text(encoding="utf-8")
    for figure in sorted((COMMITTED / "figures").glob("*.svg")):
        assert f"figures/{figure.name}" in md, f"{figure.name} is not referenced by report.md"


def test_a_stale_report_is_named_claim_by_claim(fresh):
    # The comparison itself must be able to fail, and say where.
    stale = json.loads(json.dumps(fresh))
    first = stale["claims"][0]
    first["results"][0]["status"] = "NOT_REFUTED" if first["results"][0]["status"] != \
        "NOT_REFUTED" else "PROVED"
    stale["claims"].append({"id": "gone.claim", "source": "", "statement": "",
                            "results": [{"scenario": "paper", "status": "PROVED"}]})
    diff = differences(stale, fresh)
    assert len(diff) == 2
    assert "gone.claim @ paper: committed PROVED, no longer produced" in diff
    assert [d for d in diff
            if d.startswith(f"{first['id']} @ {first['results'][0]['scenario']}: committed")]
    assert differences(fresh, fresh) == []


def report_files(folder: Path) -> dict[str, bytes]:
    """Every file of a report set, by path relative to its folder."""
    return {str(p.relative_to(folder)): p.read_bytes()
            for p in sorted(folder.rglob("*")) if p.is_file()}


def test_the_committed_report_is_what_the_readme_command_writes(fresh_quick_audit):
    committed, fresh = report_files(COMMITTED), report_files(fresh_quick_audit)
    missing = sorted(fresh.keys() - committed.keys())
    extra = sorted(committed.keys() - fresh.keys())
    changed = sorted(k for k in committed.keys() & fresh.keys() if committed[k] != fresh[k])
    assert not (missing or extra or changed), (
        "reports/paper/ differs from what the README's first command writes, so running it "
        f"would leave `git status` dirty.\n  new files: {missing}\n  files no longer "
        f"written: {extra}\n  changed files: {changed}\nRegenerate with `{REGENERATE}` and "
        "commit reports/paper/ (new files included)."
    )


def test_the_readme_command_is_reproducible():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    first = re.findall(r"```sh\n(.*?)```", text.split("## Quick start", 1)[1], flags=re.S)[0]
    args = shlex.split(first.split("apfcheck verify", 1)[1].split("&&", 1)[0])
    assert args[args.index("--out") + 1] == "reports/paper"
    assert "--timings" not in args  # wall-clock data would change the files on every run

