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


def assert_force_is_minus_gradient(scenario, points, goal, *, finite_at_least: int) -> None:
    """The simulator's force (:func:`apfcheck.sim.apf_force`, one robot at a time) is minus the
    gradient of ``scenario``'s :class:`~apfcheck.potential.PotentialModel` to 1e-9 at every
    point of ``points`` where that gradient is finite, which is more than ``finite_at_least``
    of them."""
    import numpy as np

    from apfcheck.potential import PotentialModel
    from apfcheck.sim import apf_force

    ref = -PotentialModel.from_scenario(scenario).numpy.gradient(points, goal)
    got = np.array([apf_force(scenario, p[None], goal[None])[0] for p in points])
    ok = np.isfinite(ref).all(axis=1)
    assert ok.sum() > finite_at_least
    np.testing.assert_allclose(got[ok], ref[ok], rtol=1e-9, atol=1e-9)


def idle_rule_toml(id: str = "idle-rule", text: str = "idle robots stop") -> str:
    """An ``[[assumptions]]`` table whose two readings set ``sim.idle``: ``stop``, then
    ``avoid``."""
    return f'''[[assumptions]]
id = "{id}"
text = "{text}"
readings = [
    {{ name = "stop", set = {{ sim.idle = "stop" }} }},
    {{ name = "avoid", set = {{ sim.idle = "avoid" }} }},
]
'''


def collected(func, id, source, statement, path, *, builtin=False, **spec):
    """``func`` as a claim collected from the file ``path``, declared as
    ``ClaimSpec(id, source, statement, **spec)``."""
    from pathlib import Path

    from apfcheck.claims import ClaimSpec, CollectedClaim

    return CollectedClaim(ClaimSpec(id, source, statement, **spec), func, Path(path),
                          builtin=builtin)


def confirmed(how: str, detail: str):
    """A witness re-check that confirms the witness, ``how`` and with ``detail``."""
    from apfcheck.claims import RecheckResult

    return lambda witness: RecheckResult(True, how, detail)
