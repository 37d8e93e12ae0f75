"""``apfcheck init`` on odd targets and odd names: a symlink to an empty
folder is followed, a dangling one refused with one line, and every path it prints shows
ESC, U+202E and other control or bidi characters as escapes, neither raw nor dropped."""

import ast
import io
import os
import unicodedata

import pytest

from apfcheck.cli import run

FILES = ["README.md", "proofs/claim_mine.py", "scenario.toml"]


def project_files(folder):
    return sorted(str(p.relative_to(folder)) for p in folder.rglob("*") if p.is_file())


def error_line(capsys) -> str:
    captured = capsys.readouterr()
    lines = captured.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("apfcheck: error: "), captured.err
    assert "Traceback" not in captured.err and "internal error" not in captured.err
    return lines[0]


def test_init_follows_a_symlink_to_an_empty_folder(tmp_path, capsys):
    real = tmp_path / "real"
    real.mkdir()
    os.chmod(real, 0o750)
    link = tmp_path / "link"
    link.symlink_to(real)
    assert run(["init", str(link)]) == 0
    assert link.is_symlink() and os.readlink(link) == str(real)
    assert project_files(real) == FILES
    assert oct(real.stat().st_mode & 0o777) == oct(0o750)  # the folder itself is kept
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]
    out = capsys.readouterr().out
    assert f"wrote {link / 'scenario.toml'}" in out


def test_init_into_the_empty_current_folder(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert run(["init", "."]) == 0
    assert project_files(tmp_path) == FILES
    assert os.path.samefile(os.getcwd(), tmp_path)


def test_init_refuses_a_dangling_symlink_in_one_line(tmp_path, capsys):
    link = tmp_path / "link"
    link.symlink_to(tmp_path / "gone")
    assert run(["init", str(link)]) == 4
    assert "dangling symlink" in error_line(capsys)
    assert link.is_symlink() and not (tmp_path / "gone").exists()


def test_init_refuses_a_symlink_to_a_folder_that_is_not_empty(tmp_path, capsys):
    real = tmp_path / "real"
    real.mkdir()
    (real / "mine.txt").write_text("x")
    (tmp_path / "link").symlink_to(real)
    assert run(["init", str(tmp_path / "link")]) == 4
    assert "not an empty folder" in error_line(capsys)
    assert sorted(p.name for p in real.iterdir()) == ["mine.txt"]


def test_init_where_no_folder_can_be_created_is_exit_4(capsys):
    assert run(["init", "/proc/apfcheck-audit"]) == 4
    assert "'/proc'" in error_line(capsys)


@pytest.mark.parametrize("name", [
    "audit\u202etxt.exe",           # RIGHT-TO-LEFT OVERRIDE: the line would read backwards
    "red\x1b[31maudit",             # ESC: click drops it on a pipe, printing another path
    "a\u2066b\u2069c\u200fd\u061ce",  # isolates, RLM, ALM
    "bell\x07 tab\t cr\r",
    "back\\slash\x1b",              # once escaped, the backslash is escaped too
])
def test_init_prints_control_and_bidi_characters_as_escapes(tmp_path, capsys, name):
    target = tmp_path / name
    assert run(["init", str(target)]) == 0
    out = capsys.readouterr().out
    for line in out.splitlines():
        assert line.isprintable(), line
        assert not any(unicodedata.category(c) in ("Cc", "Cf") for c in line), line
    wrote = [line.removeprefix("wrote ") for line in out.splitlines()
             if line.startswith("wrote ")]
    assert len(wrote) == 3
    for shown in wrote:
        # Read back as a string literal, the line names the very file written.
        path = ast.literal_eval('"' + shown.replace('"', '\\"') + '"')
        assert os.path.isfile(path), (shown, path)
    assert project_files(target) == FILES


def test_init_on_a_full_disk_is_exit_4_and_leaves_nothing(tmp_path, capsys, monkeypatch):
    if not os.path.exists("/dev/full"):
        pytest.skip("needs /dev/full")
    real_open = io.open

    def open_(file, mode="r", *args, **kwargs):
        if str(file).endswith("scenario.toml") and "w" in mode:
            return real_open("/dev/full", mode, *args, **kwargs)  # the kernel says ENOSPC
        return real_open(file, mode, *args, **kwargs)

    monkeypatch.setattr(io, "open", open_)
    assert run(["init", str(tmp_path / "audit")]) == 4
    line = error_line(capsys)
    assert "no space left on device" in line and "audit" in line
    assert list(tmp_path.iterdir()) == []
    empty = tmp_path / "empty"
    empty.mkdir()
    assert run(["init", str(empty)]) == 4
    assert "no space left on device" in error_line(capsys)
    assert list(empty.iterdir()) == []
