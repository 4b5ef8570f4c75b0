"""The job graph the study runs on: dependencies, priorities, failures, pools."""

import concurrent.futures as cf
import functools
import os
import time

import pytest

from explauto_bimanual.jobs import Job, effective_n_jobs, run_jobs


def _record(path, name, wait=0.0):
    """Append ``name`` to the file ``path`` (which process runs it does not matter) and return it."""
    time.sleep(wait)
    with open(path, "a") as f:
        f.write(name + "\n")
    return {"name": name, "pid": os.getpid()}


def _fail(message):
    raise RuntimeError(message)


def _graph(path):
    # a -> c, b -> c; d is independent and cheap; e depends on a key not in the graph (done before)
    r = functools.partial(_record, str(path))
    return [Job("a", functools.partial(r, "a"), cost=5), Job("b", functools.partial(r, "b"), cost=1),
            Job("c", functools.partial(r, "c"), deps=("a", "b"), cost=1), Job("d", functools.partial(r, "d"), cost=3),
            Job("e", functools.partial(r, "e"), deps=("earlier",), cost=0.5)]


def _order(path):
    return path.read_text().split()


def test_one_job_at_a_time_runs_the_longest_chain_first(tmp_path):
    log = tmp_path / "log"
    done = []
    results = run_jobs(_graph(log), 1, on_done=lambda job, res: done.append(job.key))
    # priorities: a 5 + c 1 = 6, d 3, b 1 + 1 = 2, c 1, e 0.5
    assert _order(log) == ["a", "d", "b", "c", "e"] == done
    assert {k: v["name"] for k, v in results.items()} == {k: k for k in "abcde"}
    assert {v["pid"] for v in results.values()} == {os.getpid()}


@pytest.mark.parametrize("make", [lambda: None, lambda: cf.ThreadPoolExecutor(3)], ids=["processes", "executor"])
def test_parallel_runs_respect_dependencies(tmp_path, make):
    log = tmp_path / "log"
    jobs = _graph(log)
    jobs[0] = Job("a", functools.partial(_record, str(log), "a", 0.3), cost=5)  # c must wait for the slow a
    executor = make()
    try:
        results = run_jobs(jobs, 2, executor=executor)
    finally:
        if executor is not None:
            executor.shutdown()
    order = _order(log)
    assert sorted(order) == list("abcde")
    assert order.index("c") > order.index("a") and order.index("c") > order.index("b")
    if executor is None:  # a pool of spawned processes
        assert os.getpid() not in {v["pid"] for v in results.values()}


def test_a_failing_job_stops_the_run_and_its_dependants(tmp_path):
    log = tmp_path / "log"
    jobs = [Job("bad", functools.partial(_fail, "boom"), cost=10),
            Job("after", functools.partial(_record, str(log), "after"), deps=("bad",))]
    for n_jobs in (1, 2):
        with pytest.raises(RuntimeError, match="boom"):
            run_jobs(jobs, n_jobs)
    assert not log.exists()


def test_bad_graphs_and_n_jobs_are_refused():
    noop = functools.partial(int, 0)
    with pytest.raises(ValueError, match="unique"):
        run_jobs([Job("a", noop), Job("a", noop)])
    with pytest.raises(ValueError, match="circle"):
        run_jobs([Job("a", noop, deps=("b",)), Job("b", noop, deps=("a",))])
    for bad in (0, 1.5, "2", True):
        with pytest.raises(ValueError, match="'n_jobs'.*%r" % (bad,)):
            effective_n_jobs(bad)
    assert effective_n_jobs(None) == 1 and effective_n_jobs(3) == 3
    from explauto_bimanual.jobs import usable_cores

    assert effective_n_jobs(-1) == usable_cores() >= 1 and effective_n_jobs(-2) == max(1, usable_cores() - 1)
    assert run_jobs([]) == {}
