"""``verify --workers N`` and ``--scheduler ADDRESS`` write the same bytes as a serial run: the
claim runs and the sensitivity re-runs are spread over processes (or a Dask cluster) and put
back in plan order; a user's own claim file travels to the cluster's workers."""

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

#: Bounds a hang, never a timing: far above what any run needs on a slow machine.
HANG_S = 1800

ROOT = Path(__file__).resolve().parents[2]
#: Cheap claims whose checks read assumptions with other readings (so there are re-runs).
CLAIMS = ("eq25.equilibrium-balance", "cbf.feasibility", "eq7.repulsive-gradient")

USER_CLAIMS = textwrap.dedent('''\
    from apfcheck.claims import Verdict, claim


    @claim(id="user.gain-positive", source="§2", statement="k_att is positive",
           scenarios="any")
    def check_gain(ctx):
        k = ctx.scenario.potential.k_att
        if k > 0:
            return Verdict.proved(f"potential.k_att = {k} > 0")
        return Verdict.inconclusive(f"potential.k_att = {k}", reason="not positive")
''')


def verify(out: Path, *extra: str) -> subprocess.CompletedProcess:
    args = [sys.executable, "-m", "apfcheck.cli", "verify", "--out", str(out), *extra]
    return subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=HANG_S)


def builtin(out: Path, *extra: str) -> bytes:
    selected = [a for c in CLAIMS for a in ("--claims-id", c)]
    proc = verify(out, *selected, *extra)
    assert proc.returncode == 0, proc.stderr
    return (out / "report.json").read_bytes()


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    return builtin(tmp_path_factory.mktemp("serial"), "--workers", "1")


def test_two_workers_write_the_serial_bytes(serial, tmp_path):
    assert builtin(tmp_path, "--workers", "2") == serial
    assert b'"reruns_made": 0' not in serial  # the re-runs were spread too


def test_a_dask_cluster_writes_the_serial_bytes(serial, tmp_path):
    distributed = pytest.importorskip("distributed")
    claims = tmp_path / "claims"
    claims.mkdir()
    (claims / "claim_user.py").write_text(USER_CLAIMS)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        assert builtin(tmp_path / "cluster", "--scheduler", cluster.scheduler_address) == serial
        # A claim file the workers cannot import travels by value.
        proc = verify(tmp_path / "user", "--claims", str(claims),
                      "--scheduler", cluster.scheduler_address, "-s", "paper")
    assert proc.returncode == 0, proc.stderr
    here = verify(tmp_path / "user-here", "--claims", str(claims), "-s", "paper",
                  "--workers", "1")
    assert here.returncode == 0, here.stderr
    assert (tmp_path / "user" / "report.json").read_bytes() == \
        (tmp_path / "user-here" / "report.json").read_bytes()
    assert b"user.gain-positive" in (tmp_path / "user" / "report.json").read_bytes()


@pytest.mark.parametrize("args, shown", [(["--workers", "0"], "--workers 0"),
                                         (["--workers", "1000000"],
                                          "workers: 1000000 worker processes, more than the"),
                                         (["--scheduler", " "], "--scheduler")])
def test_bad_worker_options_are_one_line_errors(tmp_path, args, shown):
    proc = verify(tmp_path / "bad", *args)
    assert proc.returncode == 4
    assert shown in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "bad").exists()
