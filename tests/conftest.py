"""Shared pytest configuration: headless plotting, small helpers."""

import os
import threading
import warnings

os.environ.setdefault("MPLBACKEND", "Agg")

import pytest  # noqa: E402
from hypothesis import settings  # noqa: E402
from tqdm import tqdm  # noqa: E402

import explauto_bimanual  # noqa: E402,F401  (repairs and registers before any test imports explauto)

# No tqdm monitor thread: it would be a second Python thread in the process when
# the pool tests fork (see fork_with_blas_threads_only).
tqdm.monitor_interval = 0

# Property tests draw the same examples on every machine (CI must not depend on luck), and no local
# example database changes what a run tries, so a local run is the clean clone's run;
# HYPOTHESIS_PROFILE=explore searches new ones (with `pytest --hypothesis-seed=N`).
settings.register_profile("default", derandomize=True, database=None)
settings.register_profile("explore", derandomize=False)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))


#: Python >= 3.12's notice when os.fork() runs in a process with more than one OS thread.
FORK_IN_THREADED_PROCESS = (r"This process \(pid=\d+\) is multi-threaded, use of fork\(\) may lead to "
                            r"deadlocks in the child\.")


@pytest.fixture
def fork_with_blas_threads_only():
    """For tests that run explauto's process pool with fork (the default start method on Linux before 3.14).

    numpy's and scipy's OpenBLAS keep worker threads, so Python 3.12+ warns at every fork. That is
    harmless when no other Python thread runs (checked here): OpenBLAS stops its pool around fork().
    Only that exact warning is ignored, only in these tests. joblib's reusable process pool, left by an
    earlier test, keeps management threads: it is shut down first.
    """
    from joblib.externals.loky import get_reusable_executor

    get_reusable_executor().shutdown(wait=True)
    assert threading.active_count() == 1, threading.enumerate()
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=FORK_IN_THREADED_PROCESS, category=DeprecationWarning)
        yield
