"""A report set is replaced as a whole, stale files are removed only if apfcheck wrote them,
and a run that dies half-way is repaired by the next."""

import hashlib
import json
import os
import signal
from pathlib import Path

import pytest

from apfcheck.claims import ClaimSpec, CollectedClaim, Verdict, run_claims
from apfcheck.errors import InvalidArgument
from apfcheck.report import write as write_module
from apfcheck.report import write_reports
from apfcheck.report.figures import FigureSet, RenderedFigure
from apfcheck.report.write import MANIFEST_FILE, OutputLock
from apfcheck.scenario import load_scenario
from apfcheck.settings import get_profile

SVG = '<svg xmlns="http://www.w3.org/2000/svg"><path id="{}"/></svg>\n'


def audit_saying(message):
    claims = [CollectedClaim(ClaimSpec("demo.ok", "§0", "0 = 0", scenarios="any"),
                             lambda ctx: Verdict.proved(message), Path("/p/c.py"),
                             builtin=True)]
    return run_claims(claims, {"paper": load_scenario("paper")},
                      get_profile("quick")).without_timings()


def figure_set(*keys):
    return FigureSet(tuple(RenderedFigure(k, "paper", "contour", k, "", svg=SVG.format(k))
                           for k in keys))


def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes()
            for p in sorted(folder.rglob("*")) if p.is_file() and not p.is_symlink()}


@pytest.fixture(scope="module")
def audits():
    return audit_saying("first run"), audit_saying("second run")


def test_stale_files_are_removed_only_if_apfcheck_wrote_them(audits, tmp_path):
    first, second = audits
    out = tmp_path / "out"
    outside = tmp_path / "precious.svg"
    outside.write_text("not apfcheck's")
    write_reports(first, out, ["md", "json"], figures=figure_set("paper-a", "paper-b"))
    fig = out / "figures"
    (fig / "mine.svg").write_text("<svg/>")          # a user's own figure
    (fig / "link.svg").symlink_to(outside)           # a link to a file elsewhere
    (fig / "paper-b.svg").write_text("edited by me")  # apfcheck's, changed since
    write_reports(second, out, ["md"], figures=figure_set("paper-c"))
    assert sorted(p.name for p in fig.iterdir()) == [
        "link.svg", "mine.svg", "paper-b.svg", "paper-c.svg"]  # paper-a.svg was stale
    assert outside.read_text() == "not apfcheck's"
    # report.json belonged to the first set only: it would sit beside a newer report.md.
    assert not (out / "report.json").exists()
    manifest = json.loads((out / MANIFEST_FILE).read_text())["files"]
    assert manifest == {
        "figures/paper-c.svg": hashlib.sha256(SVG.format("paper-c").encode()).hexdigest(),
        "report.md": hashlib.sha256((out / "report.md").read_bytes()).hexdigest(),
    }


def test_a_folder_without_manifest_keeps_svgs_apfcheck_did_not_draw(audits, tmp_path):
    fig = tmp_path / "figures"
    fig.mkdir()
    (fig / "user.svg").write_text("<svg/>")
    (fig / "old-apfcheck.svg").write_text(
        "<svg><metadata><dc:creator><cc:Agent><dc:title>apfcheck</dc:title></cc:Agent>"
        "</dc:creator></metadata></svg>")
    write_reports(audits[0], tmp_path, ["md"], figures=figure_set("paper-a"))
    assert sorted(p.name for p in fig.iterdir()) == ["paper-a.svg", "user.svg"]


def test_an_interrupt_while_staging_leaves_the_old_set_untouched(audits, tmp_path,
                                                                 monkeypatch):
    first, second = audits
    write_reports(first, tmp_path, ["md", "html", "json"], figures=figure_set("paper-a"))
    before = snapshot(tmp_path)
    real, calls = write_module._write_file, []

    def interrupted(target, data):
        calls.append(target)
        if len(calls) == 2:
            raise KeyboardInterrupt
        real(target, data)

    monkeypatch.setattr(write_module, "_write_file", interrupted)
    with pytest.raises(KeyboardInterrupt):
        write_reports(second, tmp_path, ["md", "html", "json"], figures=figure_set("paper-b"))
    assert snapshot(tmp_path) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        MANIFEST_FILE, "figures", "report.html", "report.json", "report.md"]


def test_ctrl_c_while_the_set_is_swapped_in_waits_until_it_is_whole(audits, tmp_path,
                                                                    monkeypatch):
    first, second = audits
    write_reports(first, tmp_path, ["md", "html", "json"], figures=False)
    real, moves = os.replace, []

    def replace_and_interrupt(src, dst):
        moves.append(dst)
        if len(moves) == 1:  # Ctrl-C right after the first file is in place
            signal.raise_signal(signal.SIGINT)
        real(src, dst)

    monkeypatch.setattr(os, "replace", replace_and_interrupt)
    with pytest.raises(KeyboardInterrupt):
        write_reports(second, tmp_path, ["md", "html", "json"], figures=False)
    for name in ("report.md", "report.html", "report.json"):
        assert "second run" in (tmp_path / name).read_text(), name
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".apfcheck-")
                and p.name != MANIFEST_FILE]


def test_a_set_torn_by_a_crash_is_finished_by_the_next_write(audits, tmp_path, monkeypatch):
    first, second = audits
    write_reports(first, tmp_path, ["md", "json"], figures=False)
    real, moves = os.replace, []

    def dies_after_one(src, dst):
        moves.append(dst)
        if len(moves) == 2:
            raise OSError("power cut")  # as if the process died here
        real(src, dst)

    monkeypatch.setattr(os, "replace", dies_after_one)
    with pytest.raises(OSError, match="power cut"):
        write_reports(second, tmp_path, ["md", "json"], figures=False)
    monkeypatch.setattr(os, "replace", real)
    # Torn, and detectably so: the committed set waits in .apfcheck-pending.
    runs = {name: "second run" in (tmp_path / name).read_text()
            for name in ("report.md", "report.json")}
    assert sorted(runs.values()) == [False, True]
    assert (tmp_path / ".apfcheck-pending").is_dir()
    # The next write into the folder completes the set first (here: a json-only set).
    write_reports(second, tmp_path, ["json"])
    assert not (tmp_path / ".apfcheck-pending").exists()
    assert "second run" in (tmp_path / "report.json").read_text()
    assert not (tmp_path / "report.md").exists()  # the older md of the finished set is stale


def test_the_lock_refuses_a_second_holder_in_another_process(tmp_path):
    import multiprocessing

    def try_lock(path, queue):
        try:
            with OutputLock(path):
                queue.put("got it")
        except InvalidArgument as exc:
            queue.put(str(exc))

    with OutputLock(tmp_path):
        ctx = multiprocessing.get_context("fork")
        queue = ctx.Queue()
        child = ctx.Process(target=try_lock, args=(tmp_path, queue))
        child.start()
        child.join(60)
        assert f"is locked by apfcheck pid {os.getpid()}" in queue.get(timeout=10)
    assert not (tmp_path / ".apfcheck.lock").exists()


def test_same_audit_same_bytes(audits, tmp_path):
    for folder in ("a", "b"):
        write_reports(audits[0], tmp_path / folder, ["md", "html", "json"],
                      figures=figure_set("paper-a"))
    assert snapshot(tmp_path / "a") == snapshot(tmp_path / "b")


def test_an_incomplete_run_says_so_in_every_format(audits, tmp_path):
    import dataclasses

    partial = dataclasses.replace(audits[0], complete=False,
                                  incomplete_reason="interrupted after 1 of 2 claim runs")
    write_reports(partial, tmp_path, ["md", "html", "json"], figures=False)
    note = "Incomplete run:</strong> interrupted after 1 of 2 claim runs"
    assert note in (tmp_path / "report.html").read_text()
    assert ("**Incomplete run:** interrupted after 1 of 2 claim runs."
            in (tmp_path / "report.md").read_text())
    doc = json.loads((tmp_path / "report.json").read_text())
    assert (doc["complete"], doc["incomplete_reason"]) == (
        False, "interrupted after 1 of 2 claim runs")


# -- only generated names are deleted, never through a symlink; a full disk ----------------


def test_a_legacy_folder_deletes_only_generated_svg_names(audits, tmp_path):
    # Without a manifest, an SVG is recognised as apfcheck's by its content; its name must
    # still be one apfcheck generates.
    fig = tmp_path / "figures"
    fig.mkdir()
    mark = "<svg><metadata><dc:title>apfcheck</dc:title></metadata></svg>"
    (fig / "My Copy.svg").write_text(mark)
    (fig / "old-contour.svg").write_text(mark)
    write_reports(audits[0], tmp_path, ["md"], figures=figure_set("paper-a"))
    assert sorted(p.name for p in fig.iterdir()) == ["My Copy.svg", "paper-a.svg"]


def test_a_figure_key_apfcheck_could_not_recognise_later_is_refused(audits, tmp_path):
    with pytest.raises(InvalidArgument, match=r"figure key must be lower-case.*'Paper A'"):
        write_reports(audits[0], tmp_path / "out", ["md"], figures=figure_set("Paper A"))
    assert not (tmp_path / "out").exists()


def test_a_renderer_writes_only_report_dot_something():
    from apfcheck.report import register_renderer

    class Licence:
        name = "licence"
        filename = "LICENSE"

        def render(self, audit, *, figures_dir="figures"):
            return "mine"

    with pytest.raises(InvalidArgument, match=r"report\.<ext>.*'LICENSE'"):
        register_renderer(Licence())


@pytest.mark.parametrize("name", ["report.md", "report.html", "figures/paper-b.svg",
                                  "report.json", MANIFEST_FILE])
def test_a_full_disk_while_staging_keeps_the_old_set(audits, tmp_path, monkeypatch, name):
    import errno

    from apfcheck.errors import OutputError

    first, second = audits
    write_reports(first, tmp_path, ["md", "html", "json"], figures=figure_set("paper-a"))
    before = snapshot(tmp_path)
    real = write_module._write_file

    def full(target, data):
        if str(target).endswith(name):
            # What the kernel says when a write finds the disk full.
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        real(target, data)

    monkeypatch.setattr(write_module, "_write_file", full)
    with pytest.raises(OutputError) as caught:
        write_reports(second, tmp_path, ["md", "html", "json"], figures=figure_set("paper-b"))
    assert caught.value.errno == errno.ENOSPC
    assert str(caught.value) == (f"out: no space left on device writing "
                                 f"{str(tmp_path / name)!r}; the report folder is left "
                                 "as it was")
    assert snapshot(tmp_path) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        MANIFEST_FILE, "figures", "report.html", "report.json", "report.md"]
