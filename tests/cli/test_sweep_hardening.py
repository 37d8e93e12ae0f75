"""Sweep and paving data cannot script a report, caches cannot lie, edges fail clearly.

Hostile inputs to ``apfcheck sweep``, ``region``, ``where`` and ``verify --where``: a forged
status, markup in any string field, a table outside the sweep folder, an edited cache entry, a
huge integer range, and a scheduler that refuses, stays silent or has a bogus address. Every
hostile input ends in a one-line error (exit 4) or a correct result.
"""

import json
import socket
from pathlib import Path

import pytest
from suite_helpers import prefix_string

from apfcheck.cli import run
from apfcheck.sweep import mutations
from apfcheck.sweep.mutations import MARK_ATTR, MARK_TAG, find_injection

DATA = Path(__file__).resolve().parent / "data"
ONE_TREE = (DATA / "one_tree.toml").read_text(encoding="utf-8")
CLAIM = ("from apfcheck.claims import Verdict, claim\n"
         "@claim(id='demo.ok', source='s', statement='t', scenarios='any')\n"
         "def ok(ctx):\n    return Verdict.proved('fine')\n")
PAYLOAD = f'"\'><{MARK_TAG} {MARK_ATTR}="1">\'" {MARK_ATTR}="2'


def _one_error_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "internal error" not in err and "Traceback" not in err
    return lines[0]


def _write_sweep(folder: Path, man: dict, rows: list, *, table: str | None = None) -> None:
    """``sweep.json`` naming ``table`` (default: the manifest's own) and the table, written
    by the sweep's own writer (Parquet or JSON lines by the name)."""
    from apfcheck.sweep.run import _write_table

    if table is not None:
        man = dict(man, table=table)
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "sweep.json").write_text(json.dumps(man), encoding="utf-8")
    name = man.get("table")
    name = name if name in ("sweep.parquet", "sweep.jsonl") else "sweep.parquet"
    _write_table(folder / name, rows, list(dict.fromkeys(c for r in rows for c in r)))


def _clean_outputs(where_out: Path) -> None:
    for f in [where_out / "where-it-holds.html", *where_out.glob("*.svg")]:
        assert find_injection(f.read_text(encoding="utf-8")) == [], f
    assert f"<{MARK_TAG}" not in (where_out / "where-it-holds.md").read_text(encoding="utf-8")


# -- statuses outside the verdict set --------------------------------------------------------


def _forged_status_sweep(folder: Path) -> Path:
    man, rows = mutations.base_sweep()
    rows[0]["thm1.convergence.status"] = 'PROVED" onmouseover="alert(1)'
    _write_sweep(folder, man, rows, table="sweep.jsonl")
    return folder


def _forged_status_paving(folder: Path) -> Path:
    pv = mutations.base_paving()
    pv["boxes"][0]["status"] = f'proved"><{MARK_TAG} onmouseover="alert(1)">'
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "p.json").write_text(json.dumps(pv), encoding="utf-8")
    return folder


@pytest.mark.parametrize("forge", [_forged_status_sweep, _forged_status_paving])
def test_where_and_verify_refuse_a_status_outside_the_verdict_set(tmp_path, capsys, forge):
    src = forge(tmp_path / "src")
    option = ["--sweep", str(src)] if (src / "sweep.json").exists() else [
        "--paving", str(src / "p.json")]
    out = tmp_path / "w"
    assert run(["where", *option, "--out", str(out)]) == 4
    line = _one_error_line(capsys.readouterr().err)
    assert "status" in line and "expected one of" in line
    assert not out.exists()

    # verify --where refuses it before the audit runs.
    (tmp_path / "one.toml").write_text(ONE_TREE, encoding="utf-8")
    (tmp_path / "claims").mkdir()
    (tmp_path / "claims" / "claim_ok.py").write_text(CLAIM, encoding="utf-8")
    report = tmp_path / "r"
    assert run(["verify", "--scenario", str(tmp_path / "one.toml"), "--claims",
                str(tmp_path / "claims"), "--format", "html", "--out", str(report),
                "--where", str(src)]) == 4
    assert "expected one of" in _one_error_line(capsys.readouterr().err)
    assert not report.exists()


# -- markup in every string field ------------------------------------------------------------


def _variants():
    """One variant per string (value or key) of a sweep's manifest and rows and of a paving,
    each with PAYLOAD put in front of it; the swept key's name is renamed in both files."""
    man, rows = mutations.base_sweep()
    for at, how in mutations.string_paths(man):
        if at[:1] == ("params",) and at[-1] == "path":
            continue
        yield "sweep.json", at, how
    for i in range(len(rows)):
        for at, how in mutations.string_paths(rows[i]):
            if at[0] not in ("potential.k_rep", "potential.rho0"):
                yield f"row {i}", at, how
    yield "swept key", ("potential.k_rep",), "key"
    for at, how in mutations.string_paths(mutations.base_paving()):
        yield "paving", at, how


def _build(folder: Path, chosen) -> None:
    """A sweep folder and a paving in ``folder`` with PAYLOAD at every ``chosen`` spot."""
    man, rows = mutations.base_sweep()
    pv = mutations.base_paving()
    # Values first, then keys from the deepest up, so that every path still leads somewhere.
    chosen = sorted(chosen, key=lambda spot: (spot[2] == "key", -len(spot[1])))
    for where, at, how in chosen:
        if where == "sweep.json":
            prefix_string(man, at, how, PAYLOAD)
        elif where.startswith("row "):
            prefix_string(rows[int(where.split()[1])], at, how, PAYLOAD)
        elif where == "swept key":
            man["params"][0]["path"] = PAYLOAD + "potential.k_rep"
            for r in rows:
                prefix_string(r, at, "key", PAYLOAD)
        else:
            prefix_string(pv, at, how, PAYLOAD)
    _write_sweep(folder, man, rows)
    (folder / "p.json").write_text(json.dumps(pv, indent=1), encoding="utf-8")


def test_markup_in_every_string_field_stays_text_in_where_and_verify_reports(tmp_path, capsys):
    # Each string field alone: `where` either refuses the folder with one line (exit 4; a
    # status, a file name, a parameter name, a required key renamed) or renders it with the
    # markup as text. Then every field that renders, all at once, through verify --where.
    rendered = []
    for k, spot in enumerate(_variants()):
        src = tmp_path / f"v{k}"
        _build(src, [spot])
        out = tmp_path / f"w{k}"
        code = run(["where", "--sweep", str(src), "--paving", str(src / "p.json"),
                    "--out", str(out)])
        err = capsys.readouterr().err
        if code == 4:
            _one_error_line(err)
            assert not out.exists()
            continue
        assert code == 0, (spot, err)
        _clean_outputs(out)
        rendered.append(spot)
    # The free-text fields are among those rendered (and so were checked above).
    kinds = {(w, at) for w, at, _ in rendered}
    assert ("sweep.json", ("base_scenario",)) in kinds and ("paving", ("scenario",)) in kinds
    assert ("swept key", ("potential.k_rep",)) in kinds
    assert any(w == "paving" and at[-1] == "detail" for w, at in kinds)

    src = tmp_path / "all"
    _build(src, rendered)
    (tmp_path / "one.toml").write_text(ONE_TREE, encoding="utf-8")
    (tmp_path / "claims").mkdir()
    (tmp_path / "claims" / "claim_ok.py").write_text(CLAIM, encoding="utf-8")
    report = tmp_path / "report"
    assert run(["where", "--sweep", str(src), "--paving", str(src / "p.json"),
                "--out", str(tmp_path / "w-all")]) == 0
    _clean_outputs(tmp_path / "w-all")
    page_where = (tmp_path / "w-all" / "where-it-holds.html").read_text(encoding="utf-8")
    assert "&lt;apfinj" in page_where  # the payload is there, as text
    assert run(["verify", "--scenario", str(tmp_path / "one.toml"), "--claims",
                str(tmp_path / "claims"), "--format", "md,html", "--out", str(report),
                "--where", str(src)]) == 0
    page = (report / "report.html").read_text(encoding="utf-8")
    assert '<section id="where-it-holds">' in page and "&lt;apfinj" in page
    assert find_injection(page) == []
    assert f"<{MARK_TAG}" not in (report / "report.md").read_text(encoding="utf-8")
    for svg in (report / "figures").glob("where-*.svg"):
        assert find_injection(svg.read_text(encoding="utf-8")) == []
    capsys.readouterr()


# -- the table stays inside the sweep folder -----------------------------------------------


@pytest.mark.parametrize("how", ["dotdot", "absolute", "symlink"])
def test_where_opens_only_a_table_inside_the_sweep_folder(tmp_path, capsys, how):
    # A valid table outside the folder: followed, `where` would draw it (exit 0).
    man, rows = mutations.base_sweep()
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    (outside / "sweep.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows),
                                         encoding="utf-8")
    src = tmp_path / "s"
    src.mkdir()
    table = {"dotdot": "../elsewhere/sweep.jsonl", "absolute": str(outside / "sweep.jsonl"),
             "symlink": "sweep.jsonl"}[how]
    if how == "symlink":
        (src / "sweep.jsonl").symlink_to(outside / "sweep.jsonl")
    (src / "sweep.json").write_text(json.dumps(dict(man, table=table)), encoding="utf-8")
    out = tmp_path / "w"
    assert run(["where", "--sweep", str(src), "--out", str(out)]) == 4
    line = _one_error_line(capsys.readouterr().err)
    assert "table" in line and ("outside the sweep folder" in line or "expected one of" in line)
    assert not out.exists()


def test_where_refuses_a_fifo_table_without_waiting(tmp_path, capsys):
    import os

    man, _ = mutations.base_sweep()
    src = tmp_path / "s"
    src.mkdir()
    (src / "sweep.json").write_text(json.dumps(dict(man, table="sweep.jsonl")), encoding="utf-8")
    os.mkfifo(src / "sweep.jsonl")
    assert run(["where", "--sweep", str(src), "--out", str(tmp_path / "w")]) == 4
    assert "not a regular file" in _one_error_line(capsys.readouterr().err)


# -- sweeps: numbers at the edge, workers, schedulers ----------------------------------------


def _sweep(tmp_path, *args):
    (tmp_path / "one.toml").write_text(ONE_TREE, encoding="utf-8")
    return run(["sweep", "--scenario", str(tmp_path / "one.toml"), *args])


def test_huge_integer_range_is_refused_before_any_work(tmp_path, capsys, in_process_cluster):
    out = tmp_path / "s"
    assert _sweep(tmp_path, "--param", "sim.seed=0:99999999999999999999:2", "--measure",
                  "simulate", "--out", str(out)) == 4
    line = _one_error_line(capsys.readouterr().err)
    assert "param sim.seed" in line and "MAX_INTEGER_PARAM" in line
    assert not out.exists()


def test_integer_range_at_the_edge_gives_a_table_with_the_invalid_point(
        tmp_path, capsys, in_process_cluster):
    from apfcheck.sweep.run import read_table

    out = tmp_path / "s"
    assert _sweep(tmp_path, "--param", "sim.seed=0:9007199254740992:2", "--param",
                  "sim.steps=5:5:1", "--measure", "simulate", "--out", str(out)) == 0
    rows = read_table(out)
    assert [r["sim.seed"] for r in rows] == [0, 2**53]
    assert rows[0]["valid"] and rows[0]["simulate.steps_run"] >= 5
    assert not rows[1]["valid"] and "sim.seed" in rows[1]["reason"]
    capsys.readouterr()


def test_negative_sampling_seed_exits_4(tmp_path, capsys):
    out = tmp_path / "s"
    assert _sweep(tmp_path, "--param", "potential.k_rep=0.1:0.3:2", "--sample", "lhs:3",
                  "--seed", "-1", "--measure", "simulate", "--out", str(out)) == 4
    assert "seed: expected an integer >= 0" in _one_error_line(capsys.readouterr().err)
    assert not out.exists()


def test_workers_beyond_the_cores_need_force(tmp_path, capsys, in_process_cluster):
    from apfcheck.sweep.commands import usable_cores

    many = str(usable_cores() + 1)
    out = tmp_path / "s"
    args = ["--param", "potential.k_rep=0.1:0.3:1", "--measure", "simulate", "--param",
            "sim.steps=5:5:1", "--workers", many, "--out", str(out)]
    assert _sweep(tmp_path, *args) == 4
    line = _one_error_line(capsys.readouterr().err)
    assert f"workers: {many} worker processes" in line and "--force" in line
    assert not out.exists()
    assert _sweep(tmp_path, *args, "--force") == 0
    capsys.readouterr()


def _closed_port() -> int:
    s = socket.socket()
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


@pytest.mark.parametrize(("address", "needle"), [
    ("garbage://x", "unknown protocol 'garbage'"),
    ("inproc://x", "unknown protocol 'inproc'"),
    ("tcp://127.0.0.1", "expected tcp://HOST:PORT"),
    ("tcp://127.0.0.1:99999", "expected tcp://HOST:PORT"),
    ("CLOSED", "connection refused"),
])
def test_a_bad_or_refusing_scheduler_exits_4_at_once(tmp_path, capsys, address, needle):
    if address == "CLOSED":
        address = f"tcp://127.0.0.1:{_closed_port()}"
    out = tmp_path / "s"
    assert _sweep(tmp_path, "--param", "potential.k_rep=0.1:0.3:2", "--measure", "simulate",
                  "--scheduler", address, "--out", str(out)) == 4
    line = _one_error_line(capsys.readouterr().err)
    assert line.startswith("apfcheck: error: scheduler") and needle in line


def test_a_silent_scheduler_port_fails_within_the_timeout(tmp_path, capsys, monkeypatch):
    # A port that accepts the connection and never answers: Dask alone waits forever there.
    from apfcheck.sweep import commands

    monkeypatch.setattr(commands, "SCHEDULER_TIMEOUT_S", 1)
    with socket.socket() as silent:
        silent.bind(("127.0.0.1", 0))
        silent.listen(4)
        address = f"tcp://127.0.0.1:{silent.getsockname()[1]}"
        assert _sweep(tmp_path, "--param", "potential.k_rep=0.1:0.3:2", "--measure",
                      "simulate", "--scheduler", address, "--out", str(tmp_path / "s")) == 4
    line = _one_error_line(capsys.readouterr().err)
    assert "did not answer as a Dask scheduler within 1 s (SCHEDULER_TIMEOUT_S)" in line


def test_an_unreachable_scheduler_host_fails_within_the_timeout(tmp_path, capsys, monkeypatch):
    # What the connection does when no host answers (a dropped SYN): it times out.
    from apfcheck.sweep import commands

    def no_answer(address, timeout=None, **_):
        raise TimeoutError("timed out")

    monkeypatch.setattr(commands, "SCHEDULER_TIMEOUT_S", 1)
    monkeypatch.setattr(socket, "create_connection", no_answer)
    assert _sweep(tmp_path, "--param", "potential.k_rep=0.1:0.3:2", "--measure", "simulate",
                  "--scheduler", "tcp://192.0.2.1:8786", "--out", str(tmp_path / "s")) == 4
    line = _one_error_line(capsys.readouterr().err)
    assert "no answer within 1 s (SCHEDULER_TIMEOUT_S)" in line


# -- caches that cannot lie ------------------------------------------------------------------


def _entries(out: Path) -> list[Path]:
    return sorted((out / "cache").glob("*.json"))


def test_resume_refuses_and_recomputes_edited_cache_entries(tmp_path, capsys,
                                                            in_process_cluster):
    from apfcheck.sweep.run import read_table

    out = tmp_path / "s"
    args = ["--param", "potential.k_rep=0.1:0.3:3", "--measure", "equilibria", "--out",
            str(out)]
    assert _sweep(tmp_path, *args) == 0
    truth = [r["equilibria.no_false_minimum"] for r in read_table(out)]
    assert truth == ["PROVED"] * 3
    entries = _entries(out)
    assert len(entries) == 3
    # 1: the verdict flipped, NaN evidence and escape codes, the seal left as it was.
    # (An entry without a seal is its record itself: the same edit, then.)
    body = json.loads(entries[0].read_text(encoding="utf-8"))
    body.get("record", body).update(no_false_minimum="REFUTED", saddles=float("nan"),
                                    goals_with_false_minimum="\x1b[2Jdock")
    entries[0].write_text(json.dumps(body), encoding="utf-8")
    # 2: re-sealed by hand over a status outside the verdict set.
    import hashlib

    body = json.loads(entries[1].read_text(encoding="utf-8"))
    body.get("record", body)["no_false_minimum"] = 'PROVED" onmouseover="alert(1)'
    canonical = json.dumps({k: v for k, v in body.items() if k != "sha256"}, sort_keys=True,
                           separators=(",", ":"), ensure_ascii=True)
    body["sha256"] = hashlib.sha256(canonical.encode("ascii")).hexdigest()
    entries[1].write_text(json.dumps(body), encoding="utf-8")
    capsys.readouterr()

    assert _sweep(tmp_path, *args, "--resume") == 0
    last = capsys.readouterr().out.strip().splitlines()[-1]
    assert ("3 points, 2 computed, 1 from cache, 0 invalid, 2 cache entries refused and "
            "recomputed (1 edited or damaged, 1 outside the schema)") in last
    assert [r["equilibria.no_false_minimum"] for r in read_table(out)] == truth
    # The recomputed entries replaced the forged ones: the next resume takes all three.
    assert _sweep(tmp_path, *args, "--resume") == 0
    assert ("0 computed, 3 from cache, 0 invalid, 0 cache entries refused"
            in capsys.readouterr().out)


def test_resume_refuses_entries_written_by_other_apfcheck_code(tmp_path, capsys, monkeypatch,
                                                              in_process_cluster):
    from apfcheck.sweep import run as sweep_run

    out = tmp_path / "s"
    args = ["--param", "potential.k_rep=0.1:0.3:2", "--measure", "equilibria", "--out",
            str(out)]
    assert _sweep(tmp_path, *args) == 0
    # Same version number, edited source: what the old code cached is not reused.
    monkeypatch.setattr(sweep_run, "code_sha256", lambda: "0" * 64)
    capsys.readouterr()
    assert _sweep(tmp_path, *args, "--resume") == 0
    assert ("2 computed, 0 from cache, 0 invalid, 2 cache entries refused and recomputed "
            "(2 from other apfcheck code)") in capsys.readouterr().out


@pytest.mark.parametrize(("env", "shown"), [({"APFCHECK_PROGRESS_INTERVAL": "0"}, True),
                                            ({"APFCHECK_PROGRESS": "0"}, False)])
def test_sweep_progress_follows_the_progress_settings(tmp_path, capsys, monkeypatch,
                                                      in_process_cluster, env, shown):
    # The sweep reports progress like every other long command: on stderr, and not at all
    # under APFCHECK_PROGRESS=0.
    for key, value in env.items():
        monkeypatch.setenv(key, value)
    assert _sweep(tmp_path, "--param", "sim.steps=5:6:2", "--measure", "simulate",
                  "--out", str(tmp_path / "s")) == 0
    captured = capsys.readouterr()
    assert ("apfcheck: sweep: 2/2 points" in captured.err) is shown, captured.err
    assert "sweep: 2/2" not in captured.out
