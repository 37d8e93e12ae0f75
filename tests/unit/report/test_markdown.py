"""The Markdown report shows every verdict, witness and re-check, and escapes user strings."""

import re

import pytest
from suite_helpers import collected, confirmed

from apfcheck.claims import Corrected, Verdict, Witness, run_claims
from apfcheck.report import MarkdownRenderer
from apfcheck.report.markdown import code_span, escape_cell
from apfcheck.scenario import load_scenario
from apfcheck.settings import get_profile

READING = " ".join(["eq. 25 is read charitably"] * 6)
LONG_TOML = "\n".join(f"line_{i} = {i}" for i in range(5))


ok = confirmed("exact re-evaluation in SymPy", "difference is 1/3")


def refuted_with_correction(ctx):
    return Verdict.refuted(
        "eq. 7 | differs\nfrom eq. 5",
        Witness(
            "trajectory",
            {"scenario_toml": LONG_TOML, "step": 12, "robots": [0, 3], "note": "a`b",
             "at": {"rho": "19/100", "grad": {"x": -1.5}}},
            recheck=ok,
        ),
        evidence={"margin": -0.02, "figures": ["traj.png"], "reading": READING},
        corrected=Corrected("E stays within [a, b]", Verdict.proved("bounds hold")),
    )


def comparison(ctx):
    return Verdict.refuted(
        "paper and code differ",
        Witness("comparison", {"rows": [
            {"parameter": "fires_repel", "paper": False, "paper-code": True},
            {"parameter": "rho0", "paper": 0.2, "paper-code": 0.2},
        ]}, recheck=ok),
    )


def searched(ctx):
    return Verdict.not_refuted("no collision found", budget={"samples": 2000})


def claim(func, id, path, source="§1", needs=(), builtin=True):
    return collected(func, id, source, f"statement of {id}", path, builtin=builtin, needs=needs)


@pytest.fixture(scope="module")
def markdown():
    scenarios = {n: load_scenario(n) for n in ("paper", "paper-code")}
    claims = [
        claim(refuted_with_correction, "eq7.form", "/p/claim_a.py", source="§2 | eq. 7"),
        claim(comparison, "code.diff", "/p/claim_b.py", needs=("preset:paper",)),
        claim(searched, "sim.safe", "/home/me/claim_mine.py", builtin=False),
    ]
    audit = run_claims(claims, scenarios, get_profile("quick").replace(seed=9))
    return MarkdownRenderer().render(audit)


def section(markdown, claim_id):
    start = markdown.index(f'<a id="{claim_id}"></a>')
    end = markdown.find("<a id=", start + 1)
    return markdown[start:end if end != -1 else None]


def cells(row):
    """Cells of a table row, splitting only on unescaped pipes."""
    return [c.strip() for c in re.split(r"(?<!\\)\|", row.strip())[1:-1]]


def test_title_and_run_info(markdown):
    assert markdown.startswith("# apfcheck audit\n")
    assert "| profile | quick |" in markdown
    assert "| seed | 9 |" in markdown
    assert re.search(r"\| libraries \| python [\d.]+, numpy [\d.]+", markdown)


def test_summary_has_one_row_per_claim_and_one_column_per_scenario(markdown):
    summary = markdown[markdown.index("## Summary"):markdown.index("## Claims")]
    rows = [line for line in summary.splitlines() if line.startswith("|")]
    assert cells(rows[0]) == ["claim", "source", "paper", "paper-code"]
    body = {cells(r)[0]: [c.split(" · ")[0] for c in cells(r)] for r in rows
            if not r.startswith("|---") and cells(r)[0] != "claim"}
    assert body["[eq7.form](#eq7.form)"] == [
        "[eq7.form](#eq7.form)", "§2 \\| eq. 7", "**REFUTED**", "**REFUTED**",
    ]
    assert body["[code.diff](#code.diff)"][2:] == [
        "**REFUTED**",
        "n/a: needs preset:paper: the scenario is the shipped preset 'paper-code'",
    ]
    assert body["[sim.safe](#sim.safe)"][2:] == ["**NOT_REFUTED**", "**NOT_REFUTED**"]
    # Every verdict carries its robustness badge.
    badges = re.findall(r"\*\*[A-Z_]+\*\* · \*(robust|reading-dependent|not assessed)\*",
                        summary)
    assert len(badges) == 5
    assert "Results, one per claim and scenario: 3 REFUTED, 2 NOT_REFUTED." in summary


def test_claim_section_shows_verdict_witness_revalidation_and_correction(markdown):
    text = section(markdown, "eq7.form")
    assert "### eq7.form" in text
    assert "- **Source:** §2 | eq. 7" in text
    assert "#### paper: **REFUTED**" in text
    assert "eq. 7 | differs from eq. 5" in text  # one line: a newline could start a block
    assert "**Witness** (`trajectory`):" in text
    assert "| step | `12` |" in text
    assert "| robots | `[0, 3]` |" in text
    assert "| note | ``a`b`` |" in text
    assert "| at.rho | `19/100` |\n| at.grad.x | `-1.5` |" in text  # nested fields flattened
    # The long TOML is not squeezed into a cell but shown whole in a code block.
    assert "| scenario_toml | see below |" in text
    assert "```\n" + LONG_TOML + "\n```" in text
    assert ("**Re-validation:** confirmed by exact re-evaluation in SymPy: difference is 1/3"
            in text)
    assert ("> **Corrected statement:** E stays within \\[a, b\\] → **PROVED**: bounds hold"
            in text)
    assert "- margin: `-0.02`" in text
    assert f"- reading: {READING}\n" in text  # long prose stays readable text
    assert "![traj.png](figures/traj.png)" in text
    assert re.search(r"Duration: \d+\.\d\d s", text)


def test_reproduce_commands(markdown):
    assert ("apfcheck verify --scenario paper-code --claims-id eq7.form --profile quick --seed 9"
            in section(markdown, "eq7.form"))
    mine = section(markdown, "sim.safe")
    assert "- **Claim file:** `/home/me/claim_mine.py`" in mine
    assert "--claims /home/me/claim_mine.py" in mine


def test_comparison_witness_is_a_table(markdown):
    text = section(markdown, "code.diff")
    assert "| parameter | paper | paper-code |" in text
    assert "| fires_repel | false | true |" in text
    assert "This claim" not in text


def test_scenario_assumptions(markdown):
    tail = markdown[markdown.index("## Scenario assumptions"):]
    paper = load_scenario("paper")
    assert "### paper\n" in tail and "### paper-code\n" in tail
    assert paper.description in tail
    assert paper.assumptions
    for assumption in paper.assumptions:
        text = assumption.text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
        assert f"- `{assumption.id}`: {text}" in tail
    assert '```toml\nname = "paper"' in tail


def test_every_table_row_has_the_header_width(markdown):
    table = []
    for line in [*markdown.splitlines(), ""]:
        if line.startswith("|"):
            table.append(line)
            continue
        if table:
            widths = {len(cells(row)) for row in table}
            assert len(widths) == 1, table
            table = []


@pytest.mark.parametrize(
    "text, expected",
    [
        ("a|b", "a\\|b"),
        ("two\nlines", "two<br>lines"),
        ("<script>", "&lt;script&gt;"),
        ("back\\slash", "back\\\\slash"),
    ],
)
def test_escape_cell(text, expected):
    assert escape_cell(text) == expected


def test_code_span_survives_backticks_and_pipes():
    assert code_span("``x``") == "``` ``x`` ```"
    assert code_span("a|b", in_table=True) == "`a\\|b`"
