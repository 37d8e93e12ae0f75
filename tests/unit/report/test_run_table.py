"""The report's run table says which versions it was written with and what its bytes hold for."""

from apfcheck.claims.runner import AuditResult
from apfcheck.report.html import HtmlRenderer
from apfcheck.report.markdown import MarkdownRenderer


def audit() -> AuditResult:
    return AuditResult("0.1.0", "quick", 1, ("paper",), (), "",
                       versions={"numpy": "2.4.6", "cvxpy": "1.9.3"})


def test_markdown_run_table_names_versions_and_the_lock():
    text = MarkdownRenderer().render(audit())
    assert "numpy 2.4.6, cvxpy 1.9.3" in text
    assert "| reproducible |" in text and "constraints.txt" in text


def test_html_run_table_names_the_lock():
    text = HtmlRenderer().render(audit())
    assert "<th>reproducible</th>" in text and "constraints.txt" in text
