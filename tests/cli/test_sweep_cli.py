"""``apfcheck sweep`` / ``region`` / ``where`` input errors: exit 4, one line, nothing written."""

from pathlib import Path

import pytest

from apfcheck.cli import run

#: Bounds a hang, never a timing: far above what any run needs on a slow machine.
HANG_S = 3600


@pytest.mark.parametrize(("args", "needle"), [
    (["--param", "potential.k_ref=0:1:2", "--claims", "thm1.convergence"],
     "unknown scenario key 'potential.k_ref'"),
    (["--param", "potential.distance=0:1:2", "--measure", "equilibria"], "is not a number"),
    (["--param", "potential.k_rep=0.4:0.1:2", "--measure", "equilibria"],
     "LO must not exceed HI"),
    (["--param", "potential.k_rep=0.1:0.4:2", "--claims", "no.such"], "unknown claim id"),
    (["--param", "potential.k_rep=0.1:0.4:2", "--measure", "volume"], "measure: expected"),
    (["--param", "potential.k_rep=0.1:0.4:2"], "give --claims"),
    (["--param", "potential.k_rep=0.1:0.4:2", "--measure", "equilibria", "--sample", "sobol"],
     "sample: expected"),
])
def test_sweep_bad_input_exits_4(tmp_path, capsys, args, needle):
    out = tmp_path / "s"
    code = run(["sweep", "--scenario", "paper-code", "--out", str(out), *args])
    err = capsys.readouterr().err
    assert code == 4
    assert needle in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_region_bad_param_exits_4(tmp_path, capsys):
    out = tmp_path / "p.json"
    code = run(["region", "--scenario", "paper-code", "--param", "alpha=0.1:0.2",
                "--out", str(out)])
    assert code == 4 and "k_rep, rho0, k_att" in capsys.readouterr().err
    assert not out.exists()


# One tree, one robot and the dock: the smallest scenario a paving decides quickly.
ONE_TREE = (Path(__file__).parent / "data" / "one_tree.toml").read_text(encoding="utf-8")


@pytest.mark.slow
def test_sigint_leaves_a_valid_table_and_resume_runs_only_the_rest(tmp_path):
    import signal
    import subprocess
    import sys
    import time

    from apfcheck.sweep.run import read_table

    (tmp_path / "one.toml").write_text(ONE_TREE, encoding="utf-8")
    args = [sys.executable, "-m", "apfcheck.cli", "sweep", "--scenario", "one.toml",
            "--param", "potential.k_rep=0.05:0.4:6", "--measure", "equilibria",
            "--workers", "1", "--out", "s"]
    p = subprocess.Popen(args, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                         text=True)
    cache = tmp_path / "s" / "cache"
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and p.poll() is None:
        if cache.is_dir() and len(list(cache.glob("*.json"))) >= 2:
            break
        time.sleep(0.1)
    p.send_signal(signal.SIGINT)
    p.communicate(timeout=60)
    assert p.returncode == 2
    done = len(read_table(tmp_path / "s"))
    assert 2 <= done < 6
    r = subprocess.run([*args, "--resume"], cwd=tmp_path, capture_output=True, text=True,
                       timeout=HANG_S)
    assert r.returncode == 0, r.stderr
    assert f"{6 - done} computed, {done} from cache" in r.stdout.splitlines()[-1]
    assert len(read_table(tmp_path / "s")) == 6


# Two robots head-on for one fire, no robot repulsion: only the CBF keeps them apart.
HEAD_ON = (Path(__file__).resolve().parent / "data" / "head_on.toml").read_text(encoding="utf-8")


def test_sampled_cbf_sweep_gives_verdicts_that_change_across_alpha_dt_one(
        tmp_path, capsys, in_process_cluster):
    from apfcheck.sweep.run import read_table

    (tmp_path / "head_on.toml").write_text(HEAD_ON, encoding="utf-8")
    out = tmp_path / "cbf"
    assert run(["sweep", "--scenario", str(tmp_path / "head_on.toml"), "--param",
                "cbf.alpha=0.5:2:2", "--param", "sim.dt=0.5:1:2", "--claims",
                "cbf.sampled-safety", "--out", str(out)]) == 0
    rows = read_table(out)
    assert len(rows) == 4
    by_point = {(r["cbf.alpha"], r["sim.dt"]): r for r in rows}
    for (alpha, dt), r in by_point.items():
        assert r["cbf.sampled-safety.evidence.alpha_dt"] == pytest.approx(alpha * dt)
        # alpha dt = 0.25, 0.5 and 1 (the edge: the pair ends exactly at d_min) are safe;
        # alpha dt = 2 lets the pair through d_min, and the witness re-check confirms it.
        expected = "REFUTED" if alpha * dt > 1 else "NOT_REFUTED"
        assert r["cbf.sampled-safety.status"] == expected, r["cbf.sampled-safety.message"]
        # (At the edge h ends at 0 up to rounding, about -5e-18: within the claim's 1e-9.)
        assert (r["cbf.sampled-safety.evidence.min_h"] < -1e-9) == (alpha * dt > 1)
    assert by_point[(2.0, 1.0)]["cbf.sampled-safety.corrected_status"] == "PROVED"

    # The phase diagram colours the verdicts (not the sign of a number).
    assert run(["where", "--sweep", str(out), "--out", str(out / "where")]) == 0
    md = (out / "where" / "where-it-holds.md").read_text(encoding="utf-8")
    assert "4 sampled points of cbf.sampled-safety.status: 3 NOT_REFUTED, 1 REFUTED" in md
    svg = (out / "where" / "where-1.svg").read_text(encoding="utf-8")
    assert svg.count('class="point REFUTED"') == 1
    assert svg.count('class="point NOT_REFUTED"') == 3
    capsys.readouterr()
