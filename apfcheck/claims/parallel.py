"""Where an audit's claim runs execute: in this process, in forked worker processes, or on a
running Dask cluster.

The runner hands :func:`run_tasks` a list of independent tasks and a function of one task;
the results come back by task index, so whatever finishes first, the audit assembles them in
plan order and the report is byte-identical for any number of workers.

Two back ends:

- ``workers > 1``: one single-process :class:`concurrent.futures.ProcessPoolExecutor` per
  worker, on the ``fork`` start method.  A forked worker inherits the collected claims (a
  user's claim file included), the loaded scenarios and every imported module, so nothing is
  re-imported or sent but a task; each task runs in the worker's main thread, where the
  ``SIGALRM`` safety limit works as in a serial run.  The workers serve the whole audit, so
  their compiled kernels and caches outlive one task, and a group of tasks (one claim file's
  checks on one scenario, one reading's re-runs) goes to one worker, the next group to
  whichever worker is free first.  (A Dask ``LocalCluster`` would spawn fresh interpreters,
  re-import everything per worker, run tasks in threads and place them without regard to
  those caches.)
- ``scheduler``: the tasks go to the Dask cluster at that address
  (:class:`distributed.Client`); claim modules that the workers cannot import by name travel
  by value (``cloudpickle.register_pickle_by_value``).

Task and result travel as ``cloudpickle`` bytes, because tasks are closures.
"""

from __future__ import annotations

import concurrent.futures as _cf
import multiprocessing
import os
import signal
import sys
from collections.abc import Callable, Hashable, Sequence
from typing import Any, TypeVar

from apfcheck.errors import InvalidArgument

__all__ = ["default_workers", "run_tasks"]

T = TypeVar("T")
R = TypeVar("R")


def default_workers() -> int:
    """The number of cores this process may run on (``verify --workers`` default).

    Examples
    --------
    >>> default_workers() >= 1
    True
    """
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # pragma: no cover - Linux has sched_getaffinity
        return max(1, os.cpu_count() or 1)


def _worker_signals() -> None:
    # Ctrl-C reaches the whole process group: the main process alone decides what to do, and
    # stops a worker with SIGTERM (whose inherited handler would raise KeyboardInterrupt).
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)


def _call_pickled(payload: bytes) -> bytes:
    import cloudpickle

    call, task = cloudpickle.loads(payload)
    return cloudpickle.dumps(call(task))


def _call_chunk(payload: bytes) -> bytes:
    import cloudpickle

    call, chunk = cloudpickle.loads(payload)
    return cloudpickle.dumps([call(t) for t in chunk])


def _chunks(tasks: Sequence[Any], group: Callable[[Any], Hashable] | None) -> list[list[int]]:
    """Task indices by group (each group in task order), the largest groups first."""
    if group is None:
        return [[i] for i in range(len(tasks))]
    by: dict[Hashable, list[int]] = {}
    for i, t in enumerate(tasks):
        by.setdefault(group(t), []).append(i)
    return sorted(by.values(), key=lambda c: (-len(c), c[0]))


def run_tasks(
    tasks: Sequence[T],
    call: Callable[[T], R],
    *,
    workers: int = 1,
    scheduler: str | None = None,
    on_done: Callable[[int, R], None] | None = None,
    pool: Any = None,
    group: Callable[[T], Hashable] | None = None,
) -> list[R]:
    """``[call(t) for t in tasks]``, run serially, on ``workers`` processes or on a cluster.

    Parameters
    ----------
    tasks
        Independent tasks.
    call
        Function of one task; in parallel it must be picklable by ``cloudpickle`` along with
        the tasks and its result.
    workers
        Number of processes; 1 runs in this process.
    scheduler
        Address of a running Dask scheduler; overrides ``workers``.
    on_done
        ``on_done(index, result)``, called in this process as each task finishes (any order),
        so that a caller interrupted halfway keeps what finished.
    pool
        An :class:`AuditPool` to reuse instead of making one for this call.
    group
        ``group(task)``: tasks with equal keys run one after the other on one worker, in task
        order, so that they share that worker's caches (the runner groups the re-runs of one
        reading, whose checks reuse one certified enumeration of the variant).

    Returns
    -------
    list
        The results, in task order.

    Raises
    ------
    Exception
        The first exception a task raised (pending tasks are cancelled, workers stopped).

    Examples
    --------
    >>> run_tasks([1, 2, 3], lambda x: x * x)
    [1, 4, 9]
    >>> run_tasks([1, 2, 3], lambda x: -x, workers=2)
    [-1, -2, -3]
    """
    if not isinstance(workers, int) or isinstance(workers, bool) or workers < 1:
        raise InvalidArgument(f"workers must be a whole number >= 1, got workers={workers!r}")
    results: dict[int, R] = {}

    def done(i: int, r: R) -> None:
        results[i] = r
        if on_done is not None:
            on_done(i, r)

    own = pool is None
    if own:
        pool = AuditPool(workers=workers, scheduler=scheduler)
    try:
        pool.map(tasks, call, done, group=group)
    finally:
        if own:
            pool.close()
    return [results[i] for i in range(len(tasks))]


class AuditPool:
    """Worker processes (or a Dask client) kept for the length of one audit.

    Parameters
    ----------
    workers
        Number of forked worker processes (ignored with ``scheduler``).
    scheduler
        Address of a running Dask scheduler.

    Examples
    --------
    >>> with AuditPool(workers=2) as pool:
    ...     run_tasks(["a", "b"], str.upper, pool=pool)
    ['A', 'B']
    """

    def __init__(self, *, workers: int = 1, scheduler: str | None = None) -> None:
        self.workers = workers
        self.scheduler = scheduler
        self._client: Any = None
        # One single-process executor per worker: a group's tasks go to one worker, one by one,
        # and each task's result still comes back as soon as it is done (an interrupted audit
        # keeps it).
        self._executors: list[_cf.ProcessPoolExecutor] = []
        if scheduler is not None:
            from distributed import Client

            self._client = Client(scheduler, set_as_default=False)
            self._ship_claim_modules()
        elif workers > 1:
            context = multiprocessing.get_context("fork")
            self._executors = [
                _cf.ProcessPoolExecutor(max_workers=1, mp_context=context,
                                        initializer=_worker_signals)
                for _ in range(workers)]

    def _ship_claim_modules(self) -> None:
        # A user's claim file is imported under a name the cluster's workers cannot import.
        import cloudpickle

        for name, module in list(sys.modules.items()):
            if name.startswith("_apfcheck_claims_") and module is not None:
                cloudpickle.register_pickle_by_value(module)

    def map(self, tasks: Sequence[Any], call: Callable[[Any], Any],
            done: Callable[[int, Any], None],
            group: Callable[[Any], Hashable] | None = None) -> None:
        """Run ``call`` over ``tasks``, calling ``done(index, result)`` as each finishes (a
        group's tasks once the whole group has); see :func:`run_tasks` for ``group``."""
        if self._client is None and not self._executors:
            for i, t in enumerate(tasks):
                done(i, call(t))
            return
        import cloudpickle

        chunks = _chunks(tasks, group)
        if self._client is not None:
            from distributed import as_completed

            # The cluster schedules whole groups (a task of its own each).
            payloads = [cloudpickle.dumps((call, [tasks[i] for i in c])) for c in chunks]
            futures = self._client.map(_call_chunk, payloads, pure=False)
            index = {f.key: k for k, f in enumerate(futures)}
            try:
                for f in as_completed(futures, loop=self._client.loop):
                    for i, r in zip(chunks[index[f.key]], cloudpickle.loads(f.result()),
                                    strict=True):
                        done(i, r)
            except BaseException:
                self._client.cancel(futures)
                raise
            return
        queue = list(reversed(chunks))  # popped from the end: largest group first
        pending: dict[_cf.Future, tuple[int, int, bool]] = {}

        def feed(k: int) -> None:
            # The next group goes to worker k once its previous one is done.
            if queue:
                chunk = queue.pop()
                for j, i in enumerate(chunk):
                    f = self._executors[k].submit(_call_pickled,
                                                  cloudpickle.dumps((call, tasks[i])))
                    pending[f] = (k, i, j == len(chunk) - 1)

        try:
            for k in range(len(self._executors)):
                feed(k)
            while pending:
                finished, _ = _cf.wait(pending, return_when=_cf.FIRST_COMPLETED)
                for f in sorted(finished, key=lambda f: pending[f][1]):
                    k, i, last = pending.pop(f)
                    done(i, cloudpickle.loads(f.result()))
                    if last:
                        feed(k)
        except BaseException:
            for f in pending:
                f.cancel()
            self.terminate()
            raise

    def terminate(self) -> None:
        """Stop the worker processes at once, running tasks included (on Ctrl-C or an error)."""
        executors, self._executors = self._executors, []
        for executor in executors:
            # A running task would otherwise hold the interpreter's exit until it finished.
            for proc in list(getattr(executor, "_processes", {}).values()):
                proc.terminate()
            executor.shutdown(wait=True, cancel_futures=True)

    def close(self) -> None:
        """Stop the workers (or close the client)."""
        for executor in self._executors:
            executor.shutdown(wait=True, cancel_futures=True)
        self._executors = []
        if self._client is not None:
            self._client.close()
            self._client = None

    def __enter__(self) -> AuditPool:
        return self

    def __exit__(self, *exc: object) -> None:
        if exc[0] is not None:
            self.terminate()
        self.close()
