"""The audit's executor: results in task order whatever finishes first, groups kept on one
worker, a task's exception re-raised in the caller, bad worker counts refused."""

import os

import pytest

from apfcheck.claims.parallel import AuditPool, run_tasks
from apfcheck.errors import InvalidArgument


def _pid_of(_task):
    return os.getpid()


def test_results_come_back_in_task_order_from_two_workers():
    # The later tasks are the quick ones, so they finish first.
    def slow_first(n):
        import time

        time.sleep(0.05 * (5 - n))
        return n * n

    seen = []
    out = run_tasks(list(range(5)), slow_first, workers=2, on_done=lambda i, r: seen.append(i))
    assert out == [0, 1, 4, 9, 16]
    assert sorted(seen) == list(range(5))


def test_a_group_runs_on_one_worker_and_the_work_is_spread():
    tasks = [("a", k) for k in range(4)] + [("b", k) for k in range(4)]
    pids = run_tasks(tasks, _pid_of, workers=2, group=lambda t: t[0])
    assert len(set(pids[:4])) == 1 and len(set(pids[4:])) == 1
    assert os.getpid() not in pids  # the work left this process


def test_one_worker_runs_here():
    assert run_tasks([1, 2], _pid_of) == [os.getpid()] * 2


def test_a_task_error_reaches_the_caller():
    def boom(n):
        if n == 2:
            raise ValueError("task 2 failed")
        return n

    with pytest.raises(ValueError, match="task 2 failed"):
        run_tasks([1, 2, 3], boom, workers=2)


@pytest.mark.parametrize("workers", [0, -1, 1.5, True])
def test_bad_worker_counts_are_refused(workers):
    with pytest.raises(InvalidArgument, match="workers"):
        run_tasks([1], str, workers=workers)


def test_a_pool_serves_several_maps():
    with AuditPool(workers=2) as pool:
        first = run_tasks([1, 2, 3], _pid_of, pool=pool)
        second = run_tasks([1, 2, 3], _pid_of, pool=pool)
    # The same worker processes both times (their caches outlive one map).
    assert len(set(first) | set(second)) <= 2 and os.getpid() not in first + second
