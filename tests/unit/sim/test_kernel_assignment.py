"""The kernel's nearest-energy assignment is scipy's, to the bit.

The simulator re-assigns inside the compiled kernel instead of returning to Python for
``linear_sum_assignment``; results must not change, ties included.
"""

import numpy as np
import pytest
from scipy.optimize import linear_sum_assignment

from apfcheck.scenario import load_scenario
from apfcheck.sim import kernels as K
from apfcheck.sim import loop, simulate_batch, with_overrides
from apfcheck.sim.allocation import assign_rows
from apfcheck.sim.state import P, build_batch


def _scratch(na, nc):
    m = max(na, nc)
    return (np.zeros(na * nc), np.zeros(m), np.zeros(m), np.zeros(m)), tuple(
        np.zeros(m, dtype=np.int64) for _ in range(8))


@pytest.mark.parametrize("integer", [False, True])
def test_lsap_matches_scipy_on_wide_matrices_with_and_without_ties(integer):
    rng = np.random.default_rng(3)
    for _ in range(400):
        na = int(rng.integers(1, 7))
        nc = na + int(rng.integers(0, 5))
        # Small integers make many exact ties: the tie-breaking must be scipy's too.
        c = rng.integers(0, 3, (na, nc)).astype(float) if integer else rng.random((na, nc))
        fw, iw = _scratch(na, nc)
        fw[0][:] = c.ravel()
        assert K._lsap(na, nc, fw, iw)
        _, cols = linear_sum_assignment(c)
        assert iw[1][:na].tolist() == cols.tolist()


def test_lsap_declines_a_non_finite_cost():
    fw, iw = _scratch(2, 2)
    fw[0][:] = [1.0, np.nan, 0.0, 2.0]
    assert not K._lsap(2, 2, fw, iw)


def test_kernel_assignment_equals_assign_rows_on_drawn_states():
    s = load_scenario("paper")
    rng = np.random.default_rng(11)
    st = build_batch([s])
    n, nf = st.positions.shape[1], st.intensity.shape[1]
    kassign, fw, iw = loop._kernel_assignment([s], n, nf)
    assert kassign.tolist() == [1]
    par = st.params
    for _ in range(300):
        st.positions[0] = rng.uniform(-1.5, 1.5, (n, 2))
        st.battery[0] = rng.choice([0.0, 10.0, 25.0, 60.0, 90.0], n)
        st.intensity[0] = rng.choice([0.0, par[0, P.FIRE_THRESHOLD], 50.0], nf)
        burning = (st.intensity[0] > par[0, P.FIRE_THRESHOLD]).tolist()
        want = assign_rows(st.positions[0].tolist(), st.battery[0].tolist(),
                           st.fires[0, :, :2].tolist(), burning, par[0, P.LOW],
                           par[0, P.RECHARGE_TO])
        assert K._assign_one(0, par, st.fires, st.positions, st.battery, st.intensity,
                             st.assign, fw, iw)
        assert st.assign[0].tolist() == want


def test_batch_results_do_not_depend_on_where_the_assignment_runs(monkeypatch):
    paper = load_scenario("paper")
    batch = [with_overrides(paper, seed=k) for k in range(12)]
    fast = simulate_batch(batch, steps=800, record=True)
    monkeypatch.setattr(loop, "KERNEL_ASSIGNMENT_MAX_CELLS", 0)  # every re-assignment in scipy
    slow = simulate_batch(batch, steps=800, record=True)
    for a, b in zip(fast, slow, strict=True):
        assert a.positions.tobytes() == b.positions.tobytes()
        assert a.event_table[0].tobytes() == b.event_table[0].tobytes()
        assert a.summary() == b.summary()


def test_a_growing_event_buffer_keeps_every_event(monkeypatch):
    # Many low-battery, recharge and fire events per scenario; the buffer starts at one step's
    # worth and must grow without losing or reordering any of them.
    import dataclasses

    paper = load_scenario("paper")
    low = dataclasses.replace(paper, robots=dataclasses.replace(
        paper.robots, battery=(26.0, 27.0, 28.0, 29.0, 30.0)))
    batch = [with_overrides(low, seed=k) for k in range(6)]
    ref = simulate_batch(batch, steps=3000)
    monkeypatch.setattr(loop, "EVENT_BUFFER_START", 0)
    small = simulate_batch(batch, steps=3000)
    assert max(len(r.event_table[0]) for r in ref) > 70  # more than the first capacity
    for a, b in zip(ref, small, strict=True):
        assert a.event_table[0].tobytes() == b.event_table[0].tobytes()
        assert a.event_table[1].tobytes() == b.event_table[1].tobytes()
        assert a.events_dropped == b.events_dropped == 0
