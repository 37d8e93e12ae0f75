"""Every command checks where it writes before it computes anything, and exits 4 with one
line when it cannot write there; a
forged manifest deletes nothing that is not apfcheck's, and a full disk is exit 4 with the old
report set kept."""

import hashlib
import json
import os
import subprocess
import sys
import textwrap

import pytest

from apfcheck.cli import run

#: Bounds a hang, never a timing: far above what any run needs on a slow machine.
HANG_S = 3600

CLAIM = textwrap.dedent('''\
    from apfcheck.claims import Verdict, claim


    @claim(id="demo.identity", source="§0", statement="1 + 1 = 2", scenarios="any")
    def check_identity(ctx):
        return Verdict.proved("exact integer arithmetic")
''')


@pytest.fixture
def claims_dir(write_claims):
    return write_claims(CLAIM)


@pytest.fixture
def nothing_runs(monkeypatch):
    """Fail the test if any command gets as far as computing."""
    def forbidden(*args, **kwargs):
        raise AssertionError("computed before the output path was checked")

    for target in ("apfcheck.claims.collect_claims", "apfcheck.claims.run_claims",
                   "apfcheck.equilibria.certify.find_critical_points",
                   "apfcheck.sim.simulate", "apfcheck.falsify.search.falsify",
                   "apfcheck.scenario.load_scenario"):
        monkeypatch.setattr(target, forbidden)


def error_line(capsys) -> str:
    err = capsys.readouterr().err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("apfcheck: error: "), err
    assert "Traceback" not in err
    return lines[0]


def verify(claims_dir, out, *extra):
    return run(["verify", "--claims", str(claims_dir), "--out", str(out), *extra])


def test_dangling_symlink_as_out_is_exit_4_up_front(claims_dir, tmp_path, capsys, nothing_runs):
    out = tmp_path / "link"
    out.symlink_to(tmp_path / "gone")
    assert verify(claims_dir, out) == 4
    assert "dangling symlink" in error_line(capsys)
    assert out.is_symlink() and not (tmp_path / "gone").exists()


def test_figures_that_cannot_be_a_folder_is_exit_4_up_front(claims_dir, tmp_path, capsys,
                                                             nothing_runs):
    out = tmp_path / "out"
    out.mkdir()
    (out / "figures").write_text("a file where the figures go")
    assert verify(claims_dir, out) == 4
    assert "figures" in error_line(capsys)
    (out / "figures").unlink()
    (out / "figures").symlink_to(tmp_path)
    assert verify(claims_dir, out) == 4
    assert "is a symlink" in error_line(capsys)


def test_figures_symlink_is_fine_when_no_figure_is_written(claims_dir, tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "figures").symlink_to(tmp_path)
    assert verify(claims_dir, out, "--format", "json") == 0
    assert (out / "figures").is_symlink()


@pytest.mark.parametrize("out", ["/proc/nope", "/proc/self/nope/deeper"])
def test_out_that_cannot_be_created_is_exit_4_up_front(claims_dir, out, capsys, nothing_runs):
    assert verify(claims_dir, out) == 4
    assert out.split("/")[1] in error_line(capsys)


def test_out_under_a_file_is_exit_4(claims_dir, tmp_path, capsys, nothing_runs):
    (tmp_path / "file").write_text("x")
    assert verify(claims_dir, tmp_path / "file" / "out") == 4
    assert "is not a directory" in error_line(capsys)


@pytest.mark.parametrize("args", [
    ["equilibria", "-s", "paper", "--goal", "dock", "--json", "/proc/x.json"],
    ["simulate", "-s", "paper", "--json", "/proc/x.json"],
    ["simulate", "-s", "paper", "--plot", "/proc/x.png"],
    ["falsify", "-p", "collision", "-s", "paper", "--out", "/proc/nope"],
])
def test_every_command_checks_its_output_before_computing(args, capsys, nothing_runs):
    assert run(args) == 4
    assert "/proc" in error_line(capsys)


def test_dangling_symlink_as_json_file_is_exit_4(tmp_path, capsys, nothing_runs):
    target = tmp_path / "eq.json"
    target.symlink_to(tmp_path / "nowhere" / "eq.json")
    assert run(["equilibria", "-s", "paper", "--goal", "dock", "--json", str(target)]) == 4
    assert "dangling symlink" in error_line(capsys)


def test_json_format_creates_no_figures_folder(claims_dir, tmp_path, capsys):
    out = tmp_path / "out"
    assert verify(claims_dir, out, "--format", "json") == 0
    assert sorted(p.name for p in out.iterdir()) == [".apfcheck-manifest.json", "report.json"]


def test_a_second_run_on_a_locked_folder_exits_4_naming_the_pid(claims_dir, tmp_path):
    out = tmp_path / "out"
    holder = subprocess.Popen(
        [sys.executable, "-c", textwrap.dedent(f"""\
            import sys, time
            from apfcheck.report.write import OutputLock
            with OutputLock({str(out)!r}):
                print("locked", flush=True)
                sys.stdin.readline()
            """)],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        proc = subprocess.run([sys.executable, "-m", "apfcheck.cli", "verify", "--claims",
                               str(claims_dir), "--out", str(out), "--format", "json"],
                              capture_output=True, text=True, timeout=HANG_S)
    finally:
        holder.communicate("done\n", timeout=60)
    assert proc.returncode == 4, proc.stderr
    assert proc.stderr == (f"apfcheck: error: out: {str(out)!r} is locked by apfcheck pid "
                           f"{holder.pid} (another run is writing its reports there); wait for "
                           "it or choose another --out\n")
    assert not (out / "report.json").exists()
    # Released: the lock file is gone and the folder is free again.
    assert not os.path.lexists(out / ".apfcheck.lock")
    assert verify(claims_dir, out, "--format", "json") == 0


# -- a manifest is a hint; it cannot make verify delete a stranger's file -----------------


def sha256(path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def forge_manifest(out, *paths):
    """A manifest listing ``paths`` (relative to ``out``) with their true digests."""
    files = {str(p.relative_to(out)): sha256(p) for p in paths}
    (out / ".apfcheck-manifest.json").write_text(json.dumps({"files": files}))


def figures_elsewhere(tmp_path, folder, name, text):
    """``folder/figures`` made a symlink to a folder outside ``folder`` that holds the file
    ``name`` (``text``); returns that file."""
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / name).write_text(text)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "figures").symlink_to(elsewhere)
    return elsewhere / name


def test_a_forged_manifest_deletes_no_file_outside_out_nor_a_user_file_in_it(claims_dir,
                                                                             tmp_path):
    out = tmp_path / "out"
    precious = figures_elsewhere(tmp_path, out, "precious.txt", "a file outside --out")
    licence = out / "LICENSE"
    licence.write_text("the user's own file")
    forge_manifest(out, out / "figures" / "precious.txt", licence)
    assert verify(claims_dir, out, "--format", "json") == 0
    assert precious.read_text() == "a file outside --out"
    assert licence.read_text() == "the user's own file"
    assert (out / "figures").is_symlink()


def test_a_generated_name_is_not_deleted_through_a_symlinked_figures_folder(claims_dir,
                                                                            tmp_path):
    # Even a name apfcheck does generate: the folder it sits in is somebody else's.
    out = tmp_path / "out"
    svg = figures_elsewhere(tmp_path, out, "paper-contour.svg", "<svg>someone else's figure</svg>")
    forge_manifest(out, out / "figures" / svg.name)
    assert verify(claims_dir, out, "--format", "json") == 0
    assert svg.read_text() == "<svg>someone else's figure</svg>"


@pytest.mark.parametrize("name", ["LICENSE", "notes.md", "report.json.bak", "figures/mine.txt",
                                  "figures/Upper.svg", "figures/my figure.svg"])
def test_only_names_apfcheck_generates_are_deleted(claims_dir, tmp_path, name):
    out = tmp_path / "out"
    (out / "figures").mkdir(parents=True)
    user = out / name
    user.write_text("the user's")
    forge_manifest(out, user)
    assert verify(claims_dir, out, "--format", "json") == 0
    assert user.read_text() == "the user's"
    # A stale report of apfcheck's own, unchanged, is still cleaned up.
    (out / "report.md").write_text("# an old report")
    forge_manifest(out, out / "report.md")
    assert verify(claims_dir, out, "--format", "json") == 0
    assert not (out / "report.md").exists()


def test_a_forged_pending_set_moves_no_file_in_from_outside(claims_dir, tmp_path):
    # A half-finished set (".apfcheck-pending") is completed by the next run; a forged one
    # whose figures/ is a symlink must not pull files out of the folder it points to.
    out = tmp_path / "out"
    pending = out / ".apfcheck-pending"
    svg = figures_elsewhere(tmp_path, pending, "paper-contour.svg",
                            "<svg>someone else's figure</svg>")
    forge_manifest(pending, pending / "figures" / svg.name)
    assert verify(claims_dir, out, "--format", "json") == 0
    assert svg.read_text() == "<svg>someone else's figure</svg>"
    assert not (out / "figures").exists() and not pending.exists()


# -- a full disk is exit 4 naming the file, and the old set stays ------------------------


@pytest.fixture
def full_disk_at(monkeypatch):
    """``full_disk_at(name)``: the write of ``name`` in the staging folder hits a full disk.

    The file is opened on ``/dev/full``, so the kernel itself answers ENOSPC to the write,
    as a full file system would; every other open is left alone.
    """
    if not os.path.exists("/dev/full"):
        pytest.skip("needs /dev/full")
    real_open = os.open

    def arm(name):
        def open_(path, flags, mode=0o777, *, dir_fd=None):
            if (dir_fd is None and ".apfcheck-staging-" in str(path)
                    and os.path.basename(path) == name):
                return real_open("/dev/full", os.O_WRONLY)
            return real_open(path, flags, mode, dir_fd=dir_fd)

        monkeypatch.setattr(os, "open", open_)

    return arm


@pytest.mark.parametrize("name", ["report.json", ".apfcheck-manifest.json"])
def test_a_full_disk_is_exit_4_naming_the_file_and_keeps_the_old_set(claims_dir, tmp_path,
                                                                      capsys, full_disk_at,
                                                                      name):
    out = tmp_path / "out"
    assert verify(claims_dir, out, "--format", "json") == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    capsys.readouterr()
    full_disk_at(name)
    assert verify(claims_dir, out, "--format", "json") == 4
    line = error_line(capsys)
    assert "no space left on device" in line and repr(str(out / name)) in line, line
    assert "internal error" not in line
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_a_full_disk_leaves_no_new_folder_behind(claims_dir, tmp_path, capsys, full_disk_at):
    full_disk_at("report.json")
    out = tmp_path / "new" / "out"
    assert verify(claims_dir, out, "--format", "json") == 4
    assert "no space left on device" in error_line(capsys)
    assert not (tmp_path / "new").exists()
