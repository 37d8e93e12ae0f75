"""Helpers that several test modules share (``tests/`` is on ``sys.path`` under pytest: the
folder of the root ``conftest.py``)."""

import os

import pytest


def require_rps() -> None:
    """Skip the calling test module when the Robotarium simulator (package ``rps``) is not
    installed; in CI (``CI=true``) fail instead, since CI installs it."""
    from apfcheck.sim.robotarium_engine import rps_available

    if rps_available():
        return
    if os.environ.get("CI") == "true":
        pytest.fail("CI=true but the Robotarium simulator (rps) is not installed: "
                    "pip install -e '.[robotarium]'", pytrace=False)
    pytest.skip("the Robotarium simulator (rps) is not installed", allow_module_level=True)


def prefix_string(doc, at, how, text) -> None:
    """Put ``text`` in front of one string of ``doc``, in place: the value at path ``at``
    (``how == "value"``) or the last key of ``at`` (``how == "key"``, order kept), as
    :func:`apfcheck.sweep.mutations.string_paths` lists them."""
    parent = doc
    for part in at[:-1]:
        parent = parent[part]
    if how == "key":
        items = [(text + k if k == at[-1] else k, v) for k, v in parent.items()]
        parent.clear()
        parent.update(items)
    else:
        parent[at[-1]] = text + parent[at[-1]]
