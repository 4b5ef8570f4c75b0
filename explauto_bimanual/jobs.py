"""A graph of jobs run on a pool of processes: how the study uses every core.

The study's work splits into jobs (one experiment each: a stage's part for one
object, or one of the delta maps) that depend on each other only through the
files they write. :func:`run_jobs` runs such a graph: a job starts once the jobs
it depends on have finished, the ready job with the longest estimated path to
the end of the graph goes first (so that the longest chain, Behaviour-Based
Babbling of the box and its tasks, starts early), and as many run at once as
there are workers.

Every job is a picklable callable with no argument whose result is JSON-able;
each draws from its own seeded generators, so the results do not depend on the
number of workers, on the order the jobs run in, or on which process runs them.
``n_jobs=1`` runs them one after the other in this process.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

__all__ = ["Job", "effective_n_jobs", "run_jobs", "usable_cores"]


@dataclass(frozen=True)
class Job:
    """One unit of work.

    Parameters
    ----------
    key : hashable
        Its name, unique in the graph (e.g. ``(seed, 'events', 'box')``).
    fn : callable
        Called with no argument, in a worker process when ``n_jobs > 1``
        (so picklable: a module-level function or a ``functools.partial`` of one).
    deps : tuple of keys
        Jobs that must have finished first. A key that is not in the graph is
        taken as done (its files were written by an earlier run).
    cost : float
        Estimated seconds, used only to choose which ready job starts first.
    """

    key: Any
    fn: Callable[[], Any] = field(compare=False)
    deps: tuple[Any, ...] = ()
    cost: float = 1.0


def effective_n_jobs(n_jobs: int | None) -> int:
    """scikit-learn's convention: None is 1, -1 every usable core (:func:`usable_cores`), -2 all but one..."""
    if n_jobs is None:
        return 1
    if isinstance(n_jobs, bool) or not isinstance(n_jobs, int) or n_jobs == 0:
        raise ValueError("The 'n_jobs' parameter must be a non-zero integer (-1: every core) or None (one). Got %r "
                         "instead." % (n_jobs,))
    return n_jobs if n_jobs > 0 else max(1, usable_cores() + 1 + n_jobs)


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity where the system has one, else all)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def _priorities(jobs: Sequence[Job]) -> dict[Any, float]:
    """Each job's cost plus the costliest chain of jobs waiting on it (the "bottom level")."""
    waiting: dict[Any, list[Job]] = {j.key: [] for j in jobs}
    for j in jobs:
        for d in j.deps:
            if d in waiting:
                waiting[d].append(j)
    level: dict[Any, float] = {}

    def bottom(j: Job) -> float:
        if j.key not in level:
            level[j.key] = j.cost + max((bottom(w) for w in waiting[j.key]), default=0.0)
        return level[j.key]

    for j in jobs:
        bottom(j)
    return level


def _check_graph(jobs: Sequence[Job]) -> None:
    keys = [j.key for j in jobs]
    if len(set(keys)) != len(keys):
        raise ValueError("run_jobs: job keys must be unique; got %r" % (keys,))
    state: dict[Any, int] = {}
    by_key = {j.key: j for j in jobs}

    def visit(k: Any, path: tuple[Any, ...]) -> None:
        if state.get(k) == 2 or k not in by_key:
            return
        if state.get(k) == 1:
            raise ValueError("run_jobs: the jobs depend on each other in a circle: %r" % (path + (k,),))
        state[k] = 1
        for d in by_key[k].deps:
            visit(d, path + (k,))
        state[k] = 2

    for k in keys:
        visit(k, ())


def run_jobs(jobs: Sequence[Job], n_jobs: int | None = 1, *, executor: cf.Executor | None = None,
             on_done: Callable[[Job, Any], None] | None = None) -> dict[Any, Any]:
    """Run ``jobs`` respecting their dependencies; returns ``{key: result}``.

    Parameters
    ----------
    jobs : sequence of Job
    n_jobs : int or None, default=1
        Worker processes (see :func:`effective_n_jobs`); 1 runs every job here,
        in priority order. Ignored when ``executor`` is given.
    executor : concurrent.futures.Executor, optional
        Where to run the jobs instead of a local pool (e.g. a Dask client's
        ``get_executor()``); it is not shut down. Every ready job is submitted
        to it at once, so the order is then the executor's own.
    on_done : callable(job, result), optional
        Called here as each job finishes (progress, saving).

    The first job that raises stops the run: no further job starts, those
    running are waited for (their files stay complete), and the exception is
    raised here.
    """
    jobs = list(jobs)
    _check_graph(jobs)
    level = _priorities(jobs)
    keys = {j.key for j in jobs}
    pending = {j.key: j for j in jobs}
    results: dict[Any, Any] = {}

    def ready() -> list[Job]:
        out = [j for j in pending.values() if all(d in results or d not in keys for d in j.deps)]
        return sorted(out, key=lambda j: -level[j.key])

    workers = effective_n_jobs(n_jobs) if executor is None else None
    if executor is None and (workers == 1 or len(jobs) <= 1):
        while pending:
            job = ready()[0]
            del pending[job.key]
            results[job.key] = job.fn()
            if on_done is not None:
                on_done(job, results[job.key])
        return results

    own = executor is None
    if own:
        assert workers is not None
        pool: cf.Executor = cf.ProcessPoolExecutor(max_workers=min(workers, len(jobs)),
                                                   mp_context=multiprocessing.get_context("spawn"))
        capacity = min(workers, len(jobs))
    else:
        assert executor is not None
        pool, capacity = executor, len(jobs)
    running: dict[cf.Future[Any], Job] = {}
    failure: BaseException | None = None
    try:
        while pending or running:
            if failure is None:
                for job in ready()[:max(0, capacity - len(running))]:
                    del pending[job.key]
                    running[pool.submit(job.fn)] = job
            if not running:
                break
            finished, _ = cf.wait(running, return_when=cf.FIRST_COMPLETED)
            for future in finished:
                job = running.pop(future)
                try:
                    results[job.key] = future.result()
                except BaseException as exc:  # noqa: BLE001 -- re-raised below, after the running jobs end
                    if failure is None:
                        failure = exc
                    continue
                if on_done is not None:
                    on_done(job, results[job.key])
    except BaseException:
        for future in running:  # (on a cluster, tasks already started may still finish and write their files)
            future.cancel()
        raise
    finally:
        if own:
            pool.shutdown(wait=True, cancel_futures=True)
    if failure is not None:
        raise failure
    return results
