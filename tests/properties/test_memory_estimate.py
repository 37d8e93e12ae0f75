"""The memory budget's estimate against measured runs.

10,000 robots for 20 steps peaked at 5.19 GB while the estimate said 0.2 GB and let it
through.  ``MEASURED`` holds the peak resident memory of real ``apfcheck simulate --force``
runs, taken with ``benchmarks/bench_memory.py`` (robots on a grid, one fire per 100 robots;
Python 3.11, numpy 2.4, numba 0.68, kernels cached); the estimate must stay within 25 % of
every one of them, and the budget must refuse exactly what the estimate puts over it.  No
test here runs a simulation.
"""

import pytest
from hypothesis import given
from hypothesis import strategies as st

from apfcheck.errors import InvalidScenario
from apfcheck.scenario import limits

MiB = 2**20

#: (robots, steps, allocation, filter, recorded, measured peak RSS in MiB)
MEASURED = (
    (100, 20, "nearest-energy", "none", False, 239.6),
    (1000, 20, "nearest-energy", "none", False, 248.4),
    (3000, 20, "nearest-energy", "none", False, 326.0),
    (10000, 20, "nearest-energy", "none", False, 1198.7),
    (1000, 20, "fixed-order", "none", False, 243.4),
    (3000, 20, "fixed-order", "none", False, 257.8),
    (10000, 20, "fixed-order", "none", False, 436.4),
    (100, 200, "nearest-energy", "none", True, 282.7),
    (1000, 200, "nearest-energy", "none", True, 333.7),
    (3000, 200, "nearest-energy", "none", True, 456.0),
    (100, 2000, "nearest-energy", "none", True, 302.1),
    (50, 10, "nearest-energy", "robotarium", False, 254.8),
    (100, 10, "nearest-energy", "robotarium", False, 441.0),
    (150, 10, "nearest-energy", "robotarium", False, 1224.9),
    (200, 10, "nearest-energy", "robotarium", False, 3332.5),
    (200, 2, "nearest-energy", "cbf", False, 244.1),
    (1000, 2, "nearest-energy", "cbf", False, 333.1),
)


def _estimate(robots, steps, allocation, filter, record, batch=1):
    return limits.sim_cost(robots=robots, steps=steps, repellers=0, fires=max(1, robots // 100),
                           batch=batch, record=record, allocation=allocation, filter=filter)[0]


@pytest.mark.parametrize(("robots", "steps", "allocation", "filter", "record", "measured"),
                         MEASURED)
def test_estimate_is_within_25_percent_of_the_measured_peak(robots, steps, allocation, filter,
                                                            record, measured):
    ratio = _estimate(robots, steps, allocation, filter, record) / (measured * MiB)
    assert 0.75 <= ratio <= 1.25, ratio


def test_ten_thousand_robots_for_twenty_steps_are_judged_by_what_they_take():
    measured = 1198.7 * MiB  # nearest-energy; before its cost matrix was numpy rows: 5.19 GB
    nbytes = _estimate(10_000, 20, "nearest-energy", "none", False)
    assert abs(nbytes / measured - 1) <= 0.25
    # It fits in the budget, so it runs; six of them in one batch do not, and are refused
    # unless forced.
    limits.check_sim_budget(robots=10_000, steps=20, repellers=0, fires=100, record=False)
    with pytest.raises(InvalidScenario, match=r"^robots\.count: 10000 robots x 20 steps x 6 "
                                              r"scenarios need about .*SIM_MEMORY_BUDGET_BYTES"):
        limits.check_sim_budget(robots=10_000, steps=20, repellers=0, fires=100, batch=6,
                                record=False)
    with limits.forced():
        limits.check_sim_budget(robots=10_000, steps=20, repellers=0, fires=100, batch=6,
                                record=False)


def test_a_run_measured_over_the_budget_is_refused():
    for robots, steps, allocation, filter, record, measured in MEASURED:
        over = measured * MiB > limits.SIM_MEMORY_BUDGET_BYTES
        nbytes = _estimate(robots, steps, allocation, filter, record)
        assert (nbytes > limits.SIM_MEMORY_BUDGET_BYTES) == over, (robots, filter)


configs = st.fixed_dictionaries({
    "robots": st.integers(1, limits.MAX_ROBOTS), "steps": st.integers(1, 10**6),
    "repellers": st.integers(0, 1000), "fires": st.integers(0, 100),
    "batch": st.integers(1, 64), "record": st.booleans(),
    "allocation": st.sampled_from(["nearest-energy", "nearest", "fixed-order"]),
    "filter": st.sampled_from(["none", "robotarium", "cbf"])})


@given(configs)
def test_the_budget_refuses_exactly_what_the_estimate_puts_over_it(cfg):
    nbytes, work = limits.sim_cost(**cfg)
    assert nbytes >= limits.SIM_BASE_BYTES
    parts = limits.sim_memory_parts(**cfg)
    assert sum(parts.values()) == nbytes and min(parts.values()) >= 0
    try:
        limits.check_sim_budget(**cfg)
    except InvalidScenario as exc:
        assert nbytes > limits.SIM_MEMORY_BUDGET_BYTES or work > limits.SIM_WORK_BUDGET
        assert "--force" in str(exc)
    else:
        assert nbytes <= limits.SIM_MEMORY_BUDGET_BYTES and work <= limits.SIM_WORK_BUDGET


@given(configs, st.sampled_from(["robots", "steps", "batch"]))
def test_more_robots_steps_or_scenarios_never_need_less_memory(cfg, grow):
    bigger = {**cfg, grow: cfg[grow] + 1}
    assert limits.sim_cost(**bigger)[0] >= limits.sim_cost(**cfg)[0]
