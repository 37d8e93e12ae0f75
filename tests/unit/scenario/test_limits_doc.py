"""docs/limits.md lists every input limit with the value the code enforces, and nothing else."""

import dataclasses
import re
from pathlib import Path

from apfcheck.scenario import limits
from apfcheck.sweep import limits as sweep_limits

DOC = Path(__file__).resolve().parents[3] / "docs" / "limits.md"
ROW = re.compile(r"^\| `([A-Z][A-Z0-9_]+)` \| `(\d+)` \|", re.M)
#: The modules whose constants the page lists: scenario files, then sweeps and their files.
MODULES = (limits, sweep_limits)


def code_limits(module=None) -> dict[str, int]:
    return {name: value for m in ((module,) if module else MODULES)
            for name, value in vars(m).items()
            if name.isupper() and not name.startswith("_") and isinstance(value, int)}


def test_every_limit_constant_is_documented_with_its_value():
    documented = {name: int(value) for name, value in ROW.findall(DOC.read_text("utf-8"))}
    assert documented == code_limits()


def test_every_limit_constant_is_exported():
    for m in MODULES:
        assert set(code_limits(m)) <= set(m.__all__)


def test_readme_links_the_limits_page():
    readme = (DOC.parents[1] / "README.md").read_text("utf-8")
    assert "## Input limits" in readme and "(docs/limits.md)" in readme


PROFILE_ROW = re.compile(r"^\| `([a-z_]+)` \| (work budget|safety net) \| ([^|]+) \| ([^|]+) \| "
                         r"([^|]+) \|", re.M)


def test_every_profile_budget_is_documented_with_its_values_and_kind():
    from apfcheck.settings import PROFILES

    rows = {name: (kind, [float(v) for v in values])
            for name, kind, *values in PROFILE_ROW.findall(DOC.read_text("utf-8"))}
    # The seed is no budget: it picks the draws, not how many.
    numeric = [f.name for f in dataclasses.fields(PROFILES["quick"])
               if f.type in ("int", "float") and f.name != "seed"]
    assert sorted(rows) == sorted(numeric)
    for name, (kind, values) in rows.items():
        assert values == [float(getattr(PROFILES[p], name)) for p in ("quick", "ci", "deep")]
        # Only wall-clock limits are safety nets; everything else is counted in work.
        assert (kind == "safety net") == name.endswith("_s"), name


def test_the_figure_safety_limit_is_documented():
    from apfcheck.report.figures.data import FIGURE_TIMEOUT_S

    assert f"`FIGURE_TIMEOUT_S` in\n`apfcheck/report/figures/data.py`: {FIGURE_TIMEOUT_S:g} s" \
        in DOC.read_text("utf-8")
