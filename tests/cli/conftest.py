"""Fixtures shared by the command-line tests."""

import pytest


@pytest.fixture
def in_process_cluster(monkeypatch):
    """``apfcheck sweep`` on an in-process LocalCluster (one worker thread), not new processes."""
    distributed = pytest.importorskip("distributed")
    from apfcheck.sweep import commands

    cluster = distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False,
                                       dashboard_address=":0")
    monkeypatch.setattr(commands, "start_client",
                        lambda **_: (distributed.Client(cluster), None))
    yield cluster
    cluster.close()


@pytest.fixture
def write_claims(tmp_path):
    """``write_claims(text, folder="claims")``: a claims folder holding ``claim_demo.py``."""

    def write(text: str, folder: str = "claims"):
        path = tmp_path / folder
        path.mkdir()
        (path / "claim_demo.py").write_text(text)
        return path

    return write
