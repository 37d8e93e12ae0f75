"""report.json follows its documented contract (docs/json.md); reports are written atomically
or not at all."""

import json
import os

import numpy as np
import pytest
from suite_helpers import collected, confirmed

from apfcheck.claims import Corrected, Verdict, Witness, run_claims
from apfcheck.errors import InvalidArgument
from apfcheck.report import RENDERERS, JsonRenderer, parse_formats, register_renderer, write_reports
from apfcheck.scenario import load_scenario
from apfcheck.settings import get_profile

ok = confirmed("interval re-evaluation", "0 in grad U enclosure")


def saddle(ctx):
    return Verdict.refuted(
        "a saddle besides the goal",
        Witness("critical_point", {
            "point": np.array([0.1, -0.2]),
            "goal": (0.9, -0.9),
            "type": "saddle",
            "enclosure": [[0.09, 0.11], [-0.21, -0.19]],
        }, recheck=ok),
        evidence={"U": np.float64(0.49), "nan_margin": float("nan")},
        corrected=Corrected("converges to the critical set", Verdict.proved("LaSalle")),
    )


def proved(ctx):
    return Verdict.proved("identity holds")


@pytest.fixture(scope="module")
def audit():
    scenarios = {n: load_scenario(n) for n in ("paper", "paper-code")}
    claims = [
        collected(saddle, "thm1.convergence", "§2.1.1 Theorem 1", "converges",
                  "/p/claim_s2.py", builtin=True, scenarios="any"),
        collected(proved, "eq5.gradient", "§1.5 eq. 5", "grad", "/p/claim_s1.py",
                  builtin=True, needs=("preset:paper",)),
    ]
    return run_claims(claims, scenarios, get_profile("ci"))


def test_round_trip_has_the_design_keys(audit):
    doc = json.loads(JsonRenderer().render(audit))
    assert set(doc) == {
        "apfcheck_version", "profile", "scenarios", "claims",
        "seed", "started_at", "complete", "incomplete_reason", "versions", "scenario_info",
        "summary", "paper_refutations", "sensitivity",
    }
    assert (doc["complete"], doc["incomplete_reason"]) == (True, None)
    assert doc["profile"] == "ci"
    assert doc["scenarios"] == ["paper", "paper-code"]
    assert doc["summary"] == {
        "PROVED": 1, "REFUTED": 2, "NOT_REFUTED": 0, "INCONCLUSIVE": 0, "ERROR": 0,
    }
    thm1, eq5 = doc["claims"]
    assert set(thm1) == {"id", "kind", "source", "statement", "results", "not_applicable"}
    assert thm1["kind"] == "paper"
    assert (thm1["id"], thm1["source"]) == ("thm1.convergence", "§2.1.1 Theorem 1")
    assert [r["scenario"] for r in eq5["results"]] == ["paper"]
    result = thm1["results"][0]
    assert set(result) == {
        "scenario", "status", "message", "witness", "evidence", "timings",
        "revalidation", "corrected", "robustness",
    }
    assert result["robustness"]["status"] in ("robust", "reading-dependent", "not-assessed")
    assert result["status"] == "REFUTED"
    assert result["witness"] == {
        "kind": "critical_point",
        "point": [0.1, -0.2],
        "goal": [0.9, -0.9],
        "type": "saddle",
        "enclosure": [[0.09, 0.11], [-0.21, -0.19]],
    }
    assert result["evidence"] == {"U": 0.49, "nan_margin": "nan"}
    assert result["revalidation"] == {
        "ok": True, "method": "interval re-evaluation", "detail": "0 in grad U enclosure",
    }
    assert result["corrected"] == {
        "statement": "converges to the critical set",
        "status": "PROVED",
        "message": "LaSalle",
        "witness": None,
        "evidence": {},
        "revalidation": None,
    }
    assert set(result["timings"]) == {"total_s"} and isinstance(result["timings"]["total_s"],
                                                                 float)
    assert eq5["results"][0]["witness"] is None and eq5["results"][0]["corrected"] is None


def test_scenario_info_holds_the_scenario_files(audit):
    doc = json.loads(JsonRenderer().render(audit))
    info = doc["scenario_info"]["paper-code"]
    assert set(info) == {"description", "assumptions", "toml", "preset", "file", "census"}
    assert info["census"]["counts"]["uncovered"] == 0
    assert info["toml"].startswith('name = "paper-code"')
    # Loaded by preset name: the identity comes from the loader, and no file is involved.
    assert (info["preset"], info["file"]) == ("paper-code", None)


def test_output_is_strict_json(audit):
    text = JsonRenderer().render(audit)
    assert "NaN" not in text
    json.loads(text, parse_constant=lambda name: pytest.fail(f"non-standard constant {name}"))


def test_write_reports_writes_every_format_and_the_figures_folder(audit, tmp_path):
    out = tmp_path / "reports" / "audit"
    paths = write_reports(audit, out, ["md", "json"], figures=False)
    assert paths == [out / "report.md", out / "report.json"]
    assert json.loads((out / "report.json").read_text())["profile"] == "ci"
    assert (out / "report.md").read_text().startswith("# apfcheck audit")
    # No figures were drawn, so no figures/; the manifest lists what apfcheck wrote.
    assert sorted(p.name for p in out.iterdir()) == [
        ".apfcheck-manifest.json", "report.json", "report.md"]
    assert oct(os.stat(out / "report.md").st_mode & 0o777) == oct(0o644)


class Exploding:
    name = "boom"
    filename = "report.boom"

    def render(self, audit, *, figures_dir="figures"):
        raise RuntimeError("renderer crashed")


@pytest.fixture
def exploding():
    register_renderer(Exploding())
    yield
    del RENDERERS["boom"]


def test_nothing_is_written_when_rendering_fails(audit, tmp_path, exploding):
    out = tmp_path / "fresh"
    with pytest.raises(RuntimeError, match="renderer crashed"):
        write_reports(audit, out, ["md", "json", "boom"])
    assert not out.exists()


def test_failed_render_leaves_an_earlier_report_untouched(audit, tmp_path, exploding):
    out = tmp_path / "out"
    write_reports(audit, out, ["json"])
    before = (out / "report.json").read_text()
    with pytest.raises(RuntimeError):
        write_reports(audit, out, ["json", "boom"])
    assert (out / "report.json").read_text() == before
    assert not list(out.glob(".*.tmp"))


def test_failed_write_removes_its_temp_file(audit, tmp_path, monkeypatch):
    out = tmp_path / "out"

    def failing_rename(src, dst):
        raise OSError("disk full")

    # The rename of the staged set is the commit point: failing there writes nothing.
    monkeypatch.setattr(os, "rename", failing_rename)
    with pytest.raises(OSError, match="disk full"):
        write_reports(audit, out, ["md"])
    assert not (out / "report.md").exists()
    assert not list(out.glob(".*"))


def test_unknown_and_planned_formats(audit, tmp_path):
    with pytest.raises(InvalidArgument, match="format: expected one of"):
        write_reports(audit, tmp_path, ["pdf"])
    if "html" not in RENDERERS:
        with pytest.raises(InvalidArgument, match=r"^format: 'html' is not available yet$"):
            parse_formats("md,html")
    assert parse_formats(["md", "json,md"]) == ("md", "json")
    with pytest.raises(InvalidArgument, match="at least one"):
        parse_formats(" , ")


def test_out_dir_that_is_a_file_is_refused(audit, tmp_path):
    target = tmp_path / "taken"
    target.write_text("not a folder")
    with pytest.raises(InvalidArgument, match="not a directory"):
        write_reports(audit, target, ["md"])


def test_register_renderer_checks_its_argument():
    with pytest.raises(InvalidArgument, match="already registered"):
        register_renderer(JsonRenderer())
    with pytest.raises(InvalidArgument, match="needs name, filename and render"):
        register_renderer(object())


def timed(ctx):
    return Verdict.proved("certified", evidence={
        "goals": [{"boxes": 12, "stats": {"seconds": 0.25, "depth": 4}}], "seconds": 1.5,
        "horizon": 30.0})


def test_every_measured_time_is_in_the_timings_block_and_nowhere_else():
    claims = [collected(timed, "demo.timed", "§0", "x", "/p/c.py", builtin=True,
                        scenarios="any")]
    audit = run_claims(claims, {"paper": load_scenario("paper")}, get_profile("ci"))
    (result,) = json.loads(JsonRenderer().render(audit))["claims"][0]["results"]
    assert result["evidence"] == {"goals": [{"boxes": 12, "stats": {"depth": 4}}],
                                  "horizon": 30.0}
    assert set(result["timings"]) == {"total_s", "evidence.goals.0.stats.seconds",
                                      "evidence.seconds"}
    assert result["timings"]["evidence.goals.0.stats.seconds"] == 0.25
    # Without timings (the CLI's default) no wall-clock value is left anywhere.
    doc = json.loads(JsonRenderer().render(audit.without_timings()))
    assert doc["started_at"] is None and "timings" not in doc["claims"][0]["results"][0]
