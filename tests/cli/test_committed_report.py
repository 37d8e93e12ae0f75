"""The committed audit in reports/paper/ is current: regenerating it changes no verdict.

A fresh ``apfcheck verify --profile quick`` is compared with the committed
``reports/paper/report.json`` claim by claim and scenario by scenario, on the verdict and on
the corrected statement's verdict.  Messages, timings and library versions may differ; a
verdict may not.  When this fails, regenerate and commit the report:

    apfcheck verify --profile quick --out reports/paper
"""

import json
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
COMMITTED = ROOT / "reports" / "paper"
REGENERATE = "apfcheck verify --profile quick --out reports/paper"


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
