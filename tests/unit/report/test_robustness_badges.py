"""Reports show the claim kinds in separate groups, a robustness badge per result, the readings
that change a verdict, and the count of robust refutations of the paper."""

from pathlib import Path

import pytest
from suite_helpers import idle_rule_toml

from apfcheck.claims import ClaimSpec, CollectedClaim, RecheckResult, Verdict, Witness, run_claims
from apfcheck.report.html import HtmlRenderer
from apfcheck.report.markdown import MarkdownRenderer
from apfcheck.scenario import loads_scenario
from apfcheck.settings import get_profile

TOY = 'name = "toy"\n\n' + idle_rule_toml()


def _refuted(message):
    w = Witness("expression", {"lhs": "1", "rhs": "0", "difference": "1"},
                recheck=lambda w: RecheckResult(True, "exact", "1 != 0"))
    return Verdict.refuted(message, w)


def depends_on_idle(ctx):
    if ctx.scenario.sim.idle == "avoid":
        return Verdict.not_refuted("nothing found", budget={"episodes": 1})
    return _refuted("robots park")


def robust_refutation(ctx):
    return _refuted("1 != 0")


def finding(ctx):
    return Verdict.proved("a finding")


@pytest.fixture(scope="module")
def audit():
    def c(func, id, kind="paper"):
        return CollectedClaim(ClaimSpec(id, "§t", "statement", scenarios="any", kind=kind),
                              func, Path("/x/claim_t.py"), builtin=True)

    return run_claims([c(depends_on_idle, "t.idle"), c(robust_refutation, "t.solid"),
                       c(finding, "t.found", kind="finding")],
                      {"toy": loads_scenario(TOY)}, get_profile("quick"))


def test_markdown_groups_kinds_and_shows_badges(audit):
    md = MarkdownRenderer().render(audit)
    summary = md[md.index("## Summary"):md.index("## Claims")]
    paper, findings = summary.split("### apfcheck's findings")
    assert "### The paper's claims" in paper
    assert "[t.idle](#t.idle)" in paper and "[t.found](#t.found)" not in paper
    assert "[t.found](#t.found)" in findings
    assert "**REFUTED** · *reading-dependent*" in paper
    assert "**REFUTED** · *robust*" in paper
    assert ("2 claims of the paper refuted, each counted once however many scenarios refute "
            "it: 1 robust, 1 reading-dependent, 0 not assessed.") in summary
    section = md[md.index("### t.idle"):md.index("### t.solid")]
    assert "**Robustness:** *reading-dependent*" in section
    assert "`idle-rule=avoid → NOT_REFUTED`" in section


def test_html_groups_kinds_and_shows_badges(audit):
    page = HtmlRenderer().render(audit)
    summary = page[page.index('<section id="summary">'):page.index('<section id="claims">')]
    assert summary.index("The paper&#39;s claims") < summary.index("t.idle") \
        < summary.index("apfcheck&#39;s findings") < summary.index("t.found")
    assert '<span class="rb rb-reading-dependent"' in summary
    assert '<span class="rb rb-robust"' in summary
    assert "2 claims of the paper refuted, each counted once" in summary
    claims = page[page.index('<section id="claims">'):]
    assert "<code>idle-rule=avoid → NOT_REFUTED</code>" in claims
    assert '<tr class="changed"><td><code>idle-rule</code></td><td><code>avoid</code></td>' \
        in claims


def test_both_reports_list_each_reading_with_the_keys_it_sets(audit):
    md = MarkdownRenderer().render(audit)
    assert '`avoid` (`sim.idle = "avoid"`)' in md
    page = HtmlRenderer().render(audit)
    assert "<code>avoid</code> (<code>sim.idle = &#34;avoid&#34;</code>)" in page
