"""apfcheck.progress: a rich bar on a terminal, throttled plain lines elsewhere, silence on
request; and the equilibria search reports the settled share without changing its result."""

from __future__ import annotations

import io

from apfcheck.progress import progress_reporter


def test_plain_lines_are_throttled(monkeypatch):
    now = [0.0]
    monkeypatch.setattr("apfcheck.progress.time.monotonic", lambda: now[0])
    out = io.StringIO()
    with progress_reporter("job", 10, unit="steps", stream=out, tty=False,
                           interval_s=1.0) as update:
        for k, t in enumerate([0.5, 1.0, 1.2, 1.9, 2.5], start=1):
            now[0] = t
            update(k)
    lines = out.getvalue().splitlines()
    # Only an update a full interval after the last printed line prints: t = 1.0 and 2.5.
    assert [line.split(": ")[2].split(" ")[0] for line in lines[:-1]] == ["2/10", "5/10"]
    assert "ETA" in lines[0]
    assert lines[-1].endswith("(finished)")


def test_silent_when_nothing_was_printed():
    out = io.StringIO()
    with progress_reporter("job", 10, stream=out, tty=False, interval_s=3600) as update:
        update(10)
    assert out.getvalue() == ""


def test_switched_off_by_environment(monkeypatch):
    monkeypatch.setenv("APFCHECK_PROGRESS", "0")
    out = io.StringIO()
    with progress_reporter("job", 2, stream=out, tty=False, interval_s=0) as update:
        update(1)
    assert out.getvalue() == ""


def test_terminal_form_draws_a_rich_bar():
    out = io.StringIO()
    with progress_reporter("job", 4, unit="boxes", stream=out, tty=True) as update:
        update(2, info="best margin so far 0.5")
        update(4)
    text = out.getvalue()
    assert "job" in text and "boxes" in text


def test_equilibria_progress_is_monotone_and_changes_nothing():
    from apfcheck.equilibria.certify import find_critical_points
    from apfcheck.scenario import load_scenario

    s = load_scenario("paper-code")
    calls: list[tuple[int, float]] = []
    plain = find_critical_points(s, (0.0, -0.5), revalidate=False)
    watched = find_critical_points(s, (0.0, -0.5), revalidate=False,
                                   progress=lambda n, f: calls.append((n, f)))
    assert [cp.point for cp in plain.critical_points] == \
        [cp.point for cp in watched.critical_points]
    assert plain.complete == watched.complete
    shares = [f for _, f in calls]
    assert shares == sorted(shares) and 0 <= shares[0] and shares[-1] == 1.0
    assert calls[-1][0] == watched.stats["boxes"]


def test_equilibria_table_lists_a_bounded_number_of_points(capsys):
    import dataclasses

    from apfcheck.equilibria.certify import find_critical_points
    from apfcheck.equilibria.commands import _SHOWN_POINTS, _table
    from apfcheck.scenario import load_scenario

    report = find_critical_points(load_scenario("paper"), (0.0, -0.5), revalidate=False)
    many = dataclasses.replace(report, critical_points=report.critical_points * 30)
    _table(many)
    out = capsys.readouterr().out
    hidden = len(many.critical_points) - _SHOWN_POINTS
    assert f"... and {hidden} more critical points" in out
    import re

    rows = [int(m) for m in re.findall(r"^\S\s*(\d+)\s*\S", out, flags=re.M)]
    assert rows == list(range(1, _SHOWN_POINTS + 1))


def test_an_eta_beyond_a_day_is_unknown_in_plain_lines(monkeypatch):
    # A run that settles a sliver of the arena in 587 s would extrapolate to
    # "ETA 137258739 s"; an estimate past a day says "unknown" instead.
    now = [0.0]
    monkeypatch.setattr("apfcheck.progress.time.monotonic", lambda: now[0])
    out = io.StringIO()
    with progress_reporter("equilibria", 1.0, unit="% of the arena settled", stream=out,
                           tty=False, interval_s=1.0) as update:
        now[0] = 587.0
        update(4.3e-6, info="73472 boxes")
        now[0] = 600.0
        update(0.5)
    lines = out.getvalue().splitlines()
    assert "ETA unknown" in lines[0] and "ETA 1" not in lines[0]
    assert "ETA 600 s" in lines[1]  # half done after 600 s: a day is far off, so a number


def test_an_eta_beyond_a_day_is_unknown_on_a_terminal(monkeypatch):
    import rich.console

    now = [0.0]
    monkeypatch.setattr(rich.console, "monotonic", lambda: now[0])
    out = io.StringIO()
    with progress_reporter("job", 1.0, unit="boxes", stream=out, tty=True) as update:
        update(1e-7)
        now[0] = 20.0
        update(2e-7)  # 1e-7 per 20 s: about 6 years to go
    import re

    # Without colours, the frame drawn at 20 s says "ETA unknown", not "ETA 2314:48:53".
    text = re.sub(r"\x1b\[[0-9;?]*[A-Za-z]", "", out.getvalue())
    assert "0:00:20 ETA unknown" in text, text
    assert not re.search(r"ETA \d+:\d\d:\d\d", text), text
