"""A safety time limit is never a verdict: the run says so in one line and exits 3.

Every budget that decides a verdict is counted in work; the wall-clock limits only catch a
machine far too slow or overloaded.  These tests make such a limit fire on purpose (a claim
that sleeps past its own tiny limit, figure data that outlasts its limit) and check that
``verify`` neither passes the result off as an INCONCLUSIVE verdict nor writes a figure that
depends on the clock.
"""

import json
import time

from apfcheck.cli import run

SLEEPY = '''\
import time

from apfcheck.claims import Verdict, claim


@claim(id="demo.sleepy", source="§0", statement="returns in time", scenarios="any",
       timeout_s=0.3)
def check_sleepy(ctx):
    time.sleep(5)
    return Verdict.proved("never reached")


@claim(id="demo.budget", source="§0", statement="fits the budget", scenarios="any")
def check_budget(ctx):
    return Verdict.inconclusive("ran out", reason="the box budget of 10 was used up")
'''


def test_a_safety_stop_exits_3_with_the_line_even_under_fail_on_never(tmp_path, capsys):
    (tmp_path / "claims").mkdir()
    (tmp_path / "claims" / "claim_sleepy.py").write_text(SLEEPY, encoding="utf-8")
    out = tmp_path / "out"
    code = run(["verify", "--claims", str(tmp_path / "claims"), "--scenario", "paper",
                "--format", "json", "--fail-on", "never", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 3
    assert ("stopped by the safety time limit (machine too slow or overloaded): "
            "demo.sleepy @ paper") in err
    doc = json.loads((out / "report.json").read_text(encoding="utf-8"))
    by_id = {c["id"]: c["results"][0] for c in doc["claims"]}
    assert by_id["demo.sleepy"]["evidence"]["stopped_by"] == "safety-time-limit"
    # The budget-exhausted INCONCLUSIVE is a verdict of the profile and carries no such mark.
    assert "stopped_by" not in by_id["demo.budget"]["evidence"]


def test_figure_data_past_its_safety_limit_writes_no_report(tmp_path, capsys, monkeypatch):
    from apfcheck.report.figures import clear_figure_cache, data

    (tmp_path / "claims").mkdir()
    (tmp_path / "claims" / "claim_quick.py").write_text(
        SLEEPY.replace("timeout_s=0.3", "timeout_s=600").replace("time.sleep(5)", "pass"),
        encoding="utf-8")
    out = tmp_path / "out"
    out.mkdir()
    (out / "report.md").write_text("the previous report\n", encoding="utf-8")

    def slow_basins(*args, **kwargs):
        time.sleep(5)

    for compute in (data.equilibria_data, data.sim_data):
        monkeypatch.setattr(compute, "__kwdefaults__", {**compute.__kwdefaults__,
                                                        "timeout_s": 0.3})
    monkeypatch.setattr(data, "optional_api", lambda module, name: slow_basins)
    clear_figure_cache()
    try:
        code = run(["verify", "--claims", str(tmp_path / "claims"), "--scenario", "paper",
                    "--format", "md", "--out", str(out)])
    finally:
        clear_figure_cache()
    err = capsys.readouterr().err
    assert code == 3
    assert "stopped by the safety time limit of 0.3 s (machine too slow or overloaded)" in err
    assert "no report written" in err
    assert (out / "report.md").read_text(encoding="utf-8") == "the previous report\n"
