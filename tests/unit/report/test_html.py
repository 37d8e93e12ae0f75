"""The HTML report: every claim readable, every user string escaped, nothing fetched."""

import dataclasses
import re
from html.parser import HTMLParser
from pathlib import Path

import pytest
from suite_helpers import collected, confirmed

from apfcheck.claims import Corrected, Verdict, Witness, collect_claims, run_claims
from apfcheck.report import RENDERERS, HtmlRenderer, get_renderer
from apfcheck.report.figures import FigureSet, RenderedFigure
from apfcheck.report.html import inline_svg
from apfcheck.scenario import Assumption, load_scenario
from apfcheck.settings import get_profile

ROOT = Path(__file__).resolve().parents[3]
EVIL = "<script>alert(1)</script>"
SVG = ('<?xml version="1.0"?>\n<!DOCTYPE svg>\n<svg xmlns="http://www.w3.org/2000/svg" '
       'width="10pt" height="10pt"><metadata><x>m</x></metadata><!-- a comment -->'
       '<defs><style type="text/css">*{stroke-linejoin: round}</style>'
       '<clipPath id="c1"><rect width="5" height="5"/></clipPath></defs>'
       '<path id="p1" d="M 0 0 L 5 5" clip-path="url(#c1)"/><use xlink:href="#p1"/></svg>')


ok = confirmed("exact <re-check>", "difference is 1/3")


def refuted(ctx):
    return Verdict.refuted(
        f"message with {EVIL} & <b>bold</b>",
        Witness("state", {"variables": {"rho": "19/100", "note": EVIL},
                          "toml": "a = 1\n" * 30}, recheck=ok),
        evidence={"margin": -0.02, "reading": f"prose {EVIL}", "figures": ["fake-fig.svg",
                                                                            "other.png"]},
        corrected=Corrected(f"corrected {EVIL}", Verdict.proved("bounds <hold>")),
    )


def searched(ctx):
    return Verdict.not_refuted("no collision found", budget={"samples": 2000})


def comparison(ctx):
    return Verdict.refuted("differ", Witness("comparison", {"rows": [
        {"aspect": "trees", "paper": 2, "paper_code": 3}]}, recheck=ok))


def render(audit, figures=None):
    return HtmlRenderer().render(audit, figures=figures)


@pytest.fixture(scope="module")
def evil_audit():
    scenario = dataclasses.replace(load_scenario("paper"), name=EVIL,
                                   description=f"desc {EVIL}",
                                   assumptions=(Assumption("evil", f"assume {EVIL}"),))
    claims = [
        collected(refuted, "demo.refuted", f"§1 {EVIL}", f"statement {EVIL}", "/p/a.py",
                  builtin=True, scenarios="any"),
        collected(searched, "demo.searched", "§2", "no collisions", f"/home/{EVIL}/claim_x.py",
                  scenarios="any"),
    ]
    return run_claims(claims, {EVIL: scenario}, get_profile("quick").replace(seed=9))


@pytest.fixture(scope="module")
def evil_page(evil_audit):
    figures = FigureSet((
        RenderedFigure("fake-fig", EVIL, "contour", f"Fig. 2 {EVIL}", f"caption {EVIL}",
                       svg=SVG),
        RenderedFigure("gone", EVIL, "trajectories", "Fig. 4", "", unavailable=f"no {EVIL}"),
    ))
    return render(evil_audit, figures)


class Collector(HTMLParser):
    def __init__(self):
        super().__init__()
        self.tags, self.ids, self.hrefs, self.attrs = [], set(), [], []

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        for name, value in attrs:
            self.attrs.append((tag, name, value))
            if name == "id":
                self.ids.add(value)
            if name in ("href", "xlink:href"):
                self.hrefs.append(value)


def parsed(page):
    c = Collector()
    c.feed(page)
    return c


def test_html_is_registered_and_is_a_default_format():
    assert get_renderer("html").filename == "report.html"
    assert "html" in RENDERERS


def test_a_scenario_named_script_renders_as_text(evil_page):
    assert EVIL not in evil_page
    assert "&lt;script&gt;alert(1)&lt;/script&gt;" in evil_page
    assert "<b>bold</b>" not in evil_page and "&lt;b&gt;bold&lt;/b&gt;" in evil_page
    c = parsed(evil_page)
    assert "script" not in c.tags
    assert not [a for a in c.attrs if a[1].startswith("on")]


def test_every_user_string_is_escaped_everywhere(evil_page):
    for text in ("statement ", "§1 ", "desc ", "assume ", "corrected ", "prose ", "Fig. 2 ",
                 "caption ", "no ", "/home/"):
        assert f"{text}&lt;script&gt;" in evil_page, text
    assert "exact &lt;re-check&gt;" in evil_page and "bounds &lt;hold&gt;" in evil_page


def test_the_page_fetches_nothing(evil_page):
    c = parsed(evil_page)
    assert not {"script", "link", "iframe", "object", "embed", "img"} & set(c.tags)
    assert all(h.startswith("#") for h in c.hrefs), c.hrefs
    assert not [a for a in c.attrs if a[1] == "src"]
    assert re.search(r'http-equiv="Content-Security-Policy" content="default-src \'none\';',
                     evil_page)
    assert "url(" not in evil_page.split("<main>")[0].replace("url(#", "")


def test_every_anchor_resolves(evil_page):
    c = parsed(evil_page)
    internal = [h[1:] for h in c.hrefs if h.startswith("#")]
    assert internal
    assert [h for h in internal if h not in c.ids] == []


def test_summary_has_one_row_per_claim_and_a_badge_per_scenario(evil_page):
    summary = evil_page[evil_page.index('<table class="summary">'):]
    summary = summary[:summary.index("</table>")]
    body = summary[summary.index("<tbody>"):]
    rows = re.findall(r"<tr>(.*?)</tr>", body, flags=re.S)
    assert len(rows) == 2
    assert '<span class="badge b-REFUTED">REFUTED</span>' in rows[0]
    assert 'corrected: <span class="badge b-PROVED">PROVED</span>' in rows[0]
    assert '<span class="badge b-NOT_REFUTED">NOT_REFUTED</span>' in rows[1]
    header = re.search(r"<thead><tr>(.*?)</tr></thead>", summary, flags=re.S).group(1)
    assert header.count("<th>") == 3  # claim, source, one scenario


def test_a_claim_shows_source_statement_witness_correction_evidence_and_command(evil_page):
    claim = evil_page[evil_page.index('id="claim-demo.refuted"'):]
    claim = claim[:claim.index("</article>")]
    assert "<dt>Source</dt><dd>§1 &lt;script&gt;" in claim
    assert "<strong>Witness</strong> (<code>state</code>)" in claim
    assert "<code>variables.rho</code></td><td><code>19/100</code>" in claim
    assert "<summary>show (31 lines)</summary>" in claim  # the long field is folded
    assert "<strong>Re-validation:</strong> confirmed by exact &lt;re-check&gt;" in claim
    assert "<strong>Corrected statement:</strong> corrected &lt;script&gt;" in claim
    assert '<span class="badge b-PROVED">PROVED</span>' in claim
    assert "margin: <code>-0.02</code>" in claim
    assert '<a href="#fig-fake-fig">Fig. 2 &lt;script&gt;' in claim  # evidence figure linked
    assert "<code>figures/other.png</code> (a file under figures/)" in claim
    assert re.search(r"<pre><code>apfcheck verify --scenario .*--claims-id demo.refuted "
                     r"--profile quick --seed 9", claim)


def test_figures_are_inlined_and_missing_ones_say_why(evil_page):
    figure = evil_page[evil_page.index('<figure id="fig-fake-fig">'):]
    figure = figure[:figure.index("</figure>")]
    assert '<svg id="fig-fake-fig-svg" role="img"' in figure
    assert 'clip-path="url(#fig-fake-fig-c1)"' in figure
    assert "<!--" not in figure and "<metadata>" not in figure
    assert "<style type=\"text/css\">#fig-fake-fig-svg *{" in figure
    assert "Fig. 4: no &lt;script&gt;alert(1)&lt;/script&gt;" in evil_page


def test_without_figures_the_report_says_they_were_not_drawn(evil_audit):
    page = render(evil_audit)
    assert "Figures were not drawn for this rendering" in page


def test_paper_vs_code_table_and_assumptions_from_the_real_claims():
    # Only this claim file: collecting every claim would import codac, whose import switches
    # the FPU rounding mode for the whole test process.
    claims = collect_claims([ROOT / "proofs" / "claim_s3_paper_vs_code.py"],
                            include_builtin=False)
    assert [c.spec.id for c in claims] == ["paper-vs-code"]
    scenarios = {n: load_scenario(n) for n in ("paper", "paper-code")}
    page = render(run_claims(claims, scenarios, get_profile("quick")))
    table = page[page.index('<section id="paper-vs-code">'):]
    table = table[:table.index("</section>")]
    assert ("<tr><td>number of trees</td><td><code>2</code></td><td><code>3</code></td></tr>"
            in table)
    # The text column is what the paper says (its allocation words), not a preset's reading.
    assert "<td>task allocation</td><td><code>distance and energy</code></td>" in table
    for assumption in scenarios["paper-code"].assumptions[:3]:
        assert assumption.text.replace("&", "&amp;").replace("'", "&#39;") in page
    assert '<td>profile</td>' not in page and "<th>profile</th><td>quick</td>" in page
    assert re.search(r"<td>numpy</td><td><code>[\d.]+</code></td>", page)


def test_comparison_witness_is_a_table():
    claims = [collected(comparison, "code.diff", "§3", "same", "/p/b.py", builtin=True,
                        scenarios="any")]
    page = render(run_claims(claims, {"paper": load_scenario("paper")}, get_profile("quick")))
    assert ("<thead><tr><th>aspect</th><th>paper</th><th>paper_code</th></tr></thead>"
            in page)
    assert "<tr><td>trees</td><td>2</td><td>3</td></tr>" in page
    assert "Not available: the <code>paper-vs-code</code> claim did not run" in page


@pytest.mark.parametrize("bad", [
    '<svg><script>alert(1)</script></svg>',
    '<svg><a href="http://example.com/x"/></svg>',
    '<svg><image xlink:href="file:///etc/passwd"/></svg>',
    '<svg onload="alert(1)"></svg>',
    '<svg><foreignObject/></svg>',
])
def test_inline_svg_refuses_active_or_external_content(bad):
    with pytest.raises(ValueError, match="refusing to inline"):
        inline_svg(bad, "f")


def test_inline_svg_keeps_embedded_images_and_checks_its_prefix():
    svg = '<svg><image xlink:href="data:image/png;base64,AAAA"/></svg>'
    assert 'xlink:href="data:image/png;base64,AAAA"' in inline_svg(svg, "f")
    with pytest.raises(ValueError, match="prefix"):
        inline_svg(svg, 'a"b')


def test_a_claim_that_does_not_apply_shows_n_a_with_its_reason():
    scenarios = {n: load_scenario(n) for n in ("paper", "paper-code")}
    claims = [collected(searched, "demo.unicycle", "§3", "x", "/p/a.py", builtin=True,
                        needs=("dynamics:unicycle",))]
    page = render(run_claims(claims, scenarios, get_profile("quick")))
    reason = ("needs dynamics:unicycle: the scenario&#39;s robots.dynamics is "
              "&#39;single_integrator&#39;")
    assert f'<td class="na" title="{reason}">n/a<span class="sub">{reason}</span></td>' in page
    assert f"Not applicable on paper: {reason}" in page
    assert page.count('class="na"') == 2  # the summary cell and the claim section line
