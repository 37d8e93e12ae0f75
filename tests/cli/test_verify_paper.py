"""`apfcheck verify` on the shipped presets and claims, end to end, as a new user runs it."""

import json
import subprocess
import sys

import pytest

#: Bounds a hang, never a timing: far above what any run needs on a slow machine.
HANG_S = 3600

EXPECTED = {
    "eq7.repulsive-gradient", "eq19.attractive-gradient", "eq25.equilibrium-balance",
    "thm1.hypotheses", "thm3.hypotheses", "model.regularity", "energy.lyapunov",
    "energy.model-consistency", "unicycle.lyapunov-decrease", "paper-vs-code",
    "cbf.sampled-safety",
}
REQUIRED_WITNESS_FIELDS = {
    "critical_point": {"point", "goal", "type", "enclosure"},
    "state": {"variables"},
    "trajectory": {"scenario_toml", "step", "robots"},
    "expression": {"lhs", "rhs", "difference"},
    "comparison": {"rows"},
}


def _apfcheck(*args, cwd):
    return subprocess.run([sys.executable, "-m", "apfcheck.cli", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=HANG_S)


# The session's one audit (tests/conftest.py: the README's own `apfcheck verify`, into a
# temporary folder) is read here too, rather than a second whole audit of both presets: keep
# these tests on its xdist worker so that it is computed once.
pytestmark = pytest.mark.xdist_group("quick-audit")


@pytest.fixture(scope="module")
def paper_report(fresh_quick_audit):
    out = fresh_quick_audit
    return json.loads((out / "report.json").read_text(encoding="utf-8")), out


def test_report_follows_the_design_contract(paper_report):
    report, out = paper_report
    assert (out / "report.md").is_file()
    assert {"apfcheck_version", "profile", "scenarios", "claims"} <= set(report)
    assert report["scenarios"] == ["paper", "paper-code"]
    assert report["profile"] == "quick"  # the README's command takes the default profile
    for c in report["claims"]:
        assert {"id", "source", "statement", "results"} <= set(c)
        for r in c["results"]:
            assert {"scenario", "status", "message", "witness", "evidence"} <= set(r)
            assert "timings" not in r and "duration_s" not in r  # wall clock only --timings
            assert r["status"] in {"PROVED", "REFUTED", "NOT_REFUTED", "INCONCLUSIVE", "ERROR"}


def test_every_paper_claim_has_a_computed_result_per_preset(paper_report):
    report, _ = paper_report
    by_id = {c["id"]: c for c in report["claims"]}
    assert set(by_id) >= EXPECTED
    for cid in EXPECTED:
        scenarios = {r["scenario"] for r in by_id[cid]["results"]}
        want = {"paper-code"} if cid == "paper-vs-code" else {"paper", "paper-code"}
        assert scenarios == want, cid
        for r in by_id[cid]["results"]:
            assert r["status"] != "ERROR", (cid, r["message"], r["evidence"])


def test_every_refuted_result_carries_a_rechecked_witness(paper_report):
    report, _ = paper_report
    refuted = 0
    for c in report["claims"]:
        for r in c["results"]:
            for result in (r, r.get("corrected") or {}):
                if result.get("status") != "REFUTED":
                    continue
                refuted += 1
                witness = result["witness"]
                assert REQUIRED_WITNESS_FIELDS[witness["kind"]] <= set(witness)
                assert result["revalidation"]["ok"] is True, (c["id"], result["revalidation"])
                assert result["revalidation"]["method"]
    assert refuted > 0


def test_false_claims_come_with_corrected_statements(paper_report):
    report, _ = paper_report
    for c in report["claims"]:
        for r in c["results"]:
            if r["status"] != "REFUTED":
                continue
            if not r["corrected"]:
                # Left out on purpose: the only correction would restate a definition.
                assert r["evidence"]["corrected_omitted"], c["id"]
                continue
            assert r["corrected"]["statement"], c["id"]
            assert r["corrected"]["status"] in {"PROVED", "REFUTED", "NOT_REFUTED",
                                                "INCONCLUSIVE"}


def test_malformed_scenario_exits_4_with_one_line_and_writes_nothing(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "bad"\n[robots]\ncount = 5\nbattery = [90, 80]\n', encoding="utf-8")
    out = tmp_path / "out"
    proc = _apfcheck("verify", "--scenario", str(bad), "--out", str(out), cwd=tmp_path)
    assert proc.returncode == 4
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1
    assert "robots.battery" in lines[0] and "got 2" in lines[0]
    assert "Traceback" not in proc.stderr
    assert not out.exists()


def test_every_result_has_robustness_and_every_claim_a_kind(paper_report):
    report, out = paper_report
    kinds = {c["id"]: c["kind"] for c in report["claims"]}
    assert set(kinds.values()) <= {"paper", "finding"}
    assert kinds["model.hessian-jump"] == kinds["eq24.equilibrium-solutions"] == "finding"
    assert kinds["thm1.convergence"] == "paper"
    seen = set()
    for c in report["claims"]:
        for r in c["results"]:
            rb = r["robustness"]
            seen.add(rb["status"])
            assert rb["status"] in {"robust", "reading-dependent", "not-assessed"}
            assert rb["reason"], (c["id"], r["scenario"])
            for o in rb["readings"]:
                assert {"assumption", "reading", "status"} <= set(o)
                assert o["assumption"] in rb["touched"]
            if rb["status"] == "reading-dependent":
                assert any(o["status"] not in (r["status"], "not-assessed")
                           for o in rb["readings"])
    # The idle rule alone decides energy.never-depleted on paper (robots parked at u = 0).
    never = next(c for c in report["claims"] if c["id"] == "energy.never-depleted")
    paper = next(r for r in never["results"] if r["scenario"] == "paper")
    assert "idle-rule" in paper["robustness"]["touched"]
    assert {"robust", "reading-dependent"} <= seen
    assert set(report["paper_refutations"]) == {"claims", "robust", "reading-dependent",
                                                "not-assessed", "by_scenario", "results",
                                                "reruns"}
    assert report["sensitivity"]["reruns_made"] > 0
    md = (out / "report.md").read_text(encoding="utf-8")
    assert "### The paper's claims" in md and "### apfcheck's findings" in md
    assert "claims of the paper refuted, each counted once" in md
