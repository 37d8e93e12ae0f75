"""The "where it holds" section renders from a sweep and a paving."""

from apfcheck.report.html import html_section
from apfcheck.report.markdown import markdown_section
from apfcheck.report.where import svg
from apfcheck.sweep.where import phase_data

MAN = {"base_scenario": "paper-code", "params": [
    {"path": "potential.k_rep", "lo": 0.1, "hi": 0.4, "base": 0.3},
    {"path": "potential.rho0", "lo": 0.15, "hi": 0.3, "base": 0.2}]}
ROWS = [{"potential.k_rep": k, "potential.rho0": r, "valid": True,
         "thm1.convergence.status": "REFUTED" if k > 0.2 else "PROVED"}
        for k in (0.1, 0.4) for r in (0.15, 0.3)]
PAVING = {"kind": "apfcheck.paving", "scenario": "s", "goals": ["dock"],
          "params": ["k_rep", "rho0"], "domain": {"k_rep": [0.1, 0.4], "rho0": [0.15, 0.3]},
          "depth": 1, "property": "P", "base": {"k_rep": 0.3, "rho0": 0.2},
          "fractions": {"proved": 0.5, "refuted": 0.25, "undecided": 0.25},
          "boxes": [
              {"bounds": {"k_rep": [0.1, 0.25], "rho0": [0.15, 0.3]}, "status": "proved",
               "detail": "", "witness_params": None},
              {"bounds": {"k_rep": [0.25, 0.4], "rho0": [0.15, 0.225]}, "status": "refuted",
               "detail": "goal dock: certified minimum at (0, 0)",
               "witness_params": {"k_rep": 0.325, "rho0": 0.1875}},
              {"bounds": {"k_rep": [0.25, 0.4], "rho0": [0.225, 0.3]}, "status": "undecided",
               "detail": "", "witness_params": None}]}


def test_markdown_states_the_region_and_links_the_figure():
    d = phase_data(paving=PAVING, title="region")
    md = markdown_section([(d, "where-1.svg")])
    assert md.startswith("## Where it holds")
    assert "![region](where-1.svg)" in md
    assert "50% of the parameter area is certified" in md
    # Brackets are Markdown-escaped (they render as themselves, never as a link).
    assert "k_rep in \\[0.1, 0.25\\]" in md and "k_rep = 0.325" in md


def test_markdown_escapes_a_title_from_a_file():
    d = phase_data(paving=PAVING, title="[x](http://evil) <b>")
    md = markdown_section([(d, "where-1.svg")])
    assert "[x](http://evil)" not in md and "<b>" not in md


def test_svg_colours_hatches_and_marks_the_base_point():
    d = phase_data(rows=ROWS, manifest=MAN, column="thm1.convergence.status", paving=PAVING,
                   title="t")
    text = svg(d)
    assert text.count('class="point REFUTED"') == 2 and text.count('class="point PROVED"') == 2
    assert 'class="box undecided"' in text and 'fill="url(#hatch-1)"' in text
    assert 'class="base-point"' in text and d.base == (0.3, 0.2)
    assert "<section" in html_section([d]) and "<svg" in html_section([d])


def test_a_numeric_column_shows_its_sign_not_a_verdict():
    man = {"base_scenario": "paper", "params": [
        {"path": "cbf.alpha", "lo": 0.5, "hi": 2.0, "base": 1.0},
        {"path": "sim.dt", "lo": 0.5, "hi": 1.0, "base": 1.0}]}
    rows = [{"cbf.alpha": a, "sim.dt": dt, "valid": True, "c.evidence.min_h": 1.0 - a * dt}
            for a in (0.5, 2.0) for dt in (0.5, 1.0)]
    d = phase_data(rows=rows, manifest=man, column="c.evidence.min_h", title="t")
    assert [p[2] for p in d.points] == ["NONNEGATIVE", "NONNEGATIVE", "NONNEGATIVE", "NEGATIVE"]
    assert "1 NEGATIVE, 3 NONNEGATIVE" in d.words and "not a verdict" in d.words
    assert 'class="point NEGATIVE"' in svg(d) and "REFUTED" not in svg(d)
