"""Seeds x configurations of one learning algorithm, in parallel: ``explauto-bimanual sweep``.

Runs go through :mod:`joblib` (processes on this machine, ``n_jobs``); with
``scheduler='tcp://host:8786'`` the same call runs them on a Dask cluster through
joblib's dask backend (``pip install explauto-bimanual[dask]``), with no other change.
Results come back to the caller, which writes one JSON file per run (so a sweep
that was interrupted skips the runs it already has) and then aggregates them:
``sweep.json`` (per configuration: mean, 95 % confidence interval, per-seed curves)
and ``sweep.png`` (mean learning curves with confidence bands).

>>> from explauto_bimanual.sweep import parse_seeds
>>> parse_seeds("0-3,7")
[0, 1, 2, 3, 7]
"""

from __future__ import annotations

import json
import math
import os
import time
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np

from explauto_bimanual._io import FileFormatError, atomic_write_text, load_json
from explauto_bimanual._lock import FolderLock, clear_folder, folder_entries
from explauto_bimanual._validation import check_choice, check_int

__all__ = ["ALGORITHMS", "MAX_SEEDS", "SchedulerUnavailableError", "SweepDirectoryError", "parse_seeds", "run_one",
           "run_sweep"]

#: At most this many seeds in one :func:`parse_seeds` text (a typo such as 0-20000000 fails at once).
MAX_SEEDS = 10_000

#: The algorithms a sweep can run: name -> (class name, name of the first positional argument).
ALGORITHMS = {
    "cgb": ("ContextGoalBabbling", "environment_config"),
    "agb": ("AbsoluteGoalBabbling", "environment_config"),
    "ebl": ("EventBasedLearning", "obj"),
    "bbb": ("BehaviorBasedBabbling", "obj"),
}


class SchedulerUnavailableError(ConnectionError):
    """The Dask scheduler given to a sweep did not answer."""


class SweepDirectoryError(RuntimeError):
    """The output directory holds another sweep's results."""


def parse_seeds(text: str | int) -> list[int]:
    """``'0-4'`` -> [0, 1, 2, 3, 4]; ``'1,5,9'``; ``'0-2,10'``; or an int n -> range(n) when given as int.

    At most :data:`MAX_SEEDS` seeds, each in [0, 2**31 - 1].
    """
    if isinstance(text, (int, np.integer)):
        return list(range(check_int(text, "seeds", low=1, high=MAX_SEEDS, owner="parse_seeds")))
    seeds: list[int] = []
    for part in str(text).split(","):
        part = part.strip()
        try:
            if "-" in part:
                a, b = (int(x) for x in part.split("-", 1))
                if b < a:
                    raise ValueError
                if len(seeds) + (b - a + 1) > MAX_SEEDS:  # checked before expanding the range
                    raise ValueError("parse_seeds: seeds=%r gives more than %d seeds" % (text, MAX_SEEDS))
                seeds.extend(range(a, b + 1))
            else:
                seeds.append(int(part))
        except ValueError as exc:
            if "more than" in str(exc):
                raise
            raise ValueError("parse_seeds: seeds=%r is not understood; expected e.g. '0-4', '1,5,9' or '0-2,10'"
                             % text) from None
        if len(seeds) > MAX_SEEDS:
            raise ValueError("parse_seeds: seeds=%r gives more than %d seeds" % (text, MAX_SEEDS))
    if any(s < 0 or s > 2**31 - 1 for s in seeds) or len(set(seeds)) != len(seeds):
        raise ValueError("parse_seeds: seeds=%r must be distinct integers in [0, 2**31 - 1]" % text)
    return seeds


def run_one(algorithm: str, config: str, seed: int, n_iter: int, params: dict[str, Any] | None = None
            ) -> dict[str, Any]:
    """One run (what each parallel job does); returns a JSON-able dict with the learning curve.

    Module-level and self-contained so that processes (loky, spawn) and Dask
    workers can import and call it: importing :mod:`explauto_bimanual` there
    applies the explauto compatibility layer first.
    """
    import explauto_bimanual.experiments as X

    cls_name, first = ALGORITHMS[algorithm]
    kwargs = dict(params or {})
    kwargs.setdefault("progress", False)
    kwargs[first] = config
    t0 = time.perf_counter()
    xp = getattr(X, cls_name)(random_state=int(seed), **kwargs)
    xp.run(int(n_iter))
    eval_at = [int(t) for t in xp.log.eval_at]
    curve = [float(np.mean(e)) for e in xp.log.eval_errors]
    if xp.eval_every or xp.eval_at:
        # explauto evaluates *before* an iteration: add the error after the last one
        curve.append(float(np.mean(xp.evaluate())))
        eval_at.append(xp.current_step + 1)
    seconds = time.perf_counter() - t0
    size = xp.sm.size() if hasattr(xp.sm, "size") else None
    if algorithm == "bbb":
        size = xp.bimanual.size()
    elif algorithm == "ebl":
        size = int(sum(xp.learner.sizes().values()))
    return {"algorithm": algorithm, "config": config, "seed": int(seed), "n_iter": int(n_iter),
            "params": {k: v for k, v in (params or {}).items()}, "eval_at": eval_at,
            "curve": curve, "final_error": curve[-1] if curve else None, "tuples": size, "seconds": seconds}


def _run_key(algorithm: str, config: str, seed: int) -> str:
    return "%s-%s-seed%d" % (algorithm, config, seed)


def _connect(scheduler: str, timeout: float) -> Any:
    try:
        from distributed import Client
    except ImportError:  # pragma: no cover - depends on the install
        raise ImportError("--scheduler needs dask.distributed: pip install 'explauto-bimanual[dask]'") from None
    try:
        return Client(scheduler, timeout=timeout, set_as_default=False)
    except (OSError, TimeoutError) as exc:
        raise SchedulerUnavailableError("the Dask scheduler at %r did not answer within %g s (%s: %s); is it "
                                        "running and reachable from here?" % (scheduler, timeout,
                                                                             type(exc).__name__, exc)) from None


def _ci95(values: Iterable[float | None]) -> tuple[float | None, float | None]:
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], dtype=float)
    if len(v) == 0:
        return None, None
    half = 1.96 * v.std(ddof=1) / np.sqrt(len(v)) if len(v) > 1 else 0.0
    return float(v.mean()), float(half)


def aggregate(results: Sequence[dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Per configuration: seeds, mean final error with its 95 % CI half-width, mean curve and band."""
    by_config: dict[str, list[dict[str, Any]]] = {}
    for r in results:
        by_config.setdefault(r["config"], []).append(r)
    out = {}
    for config, runs in by_config.items():
        runs = sorted(runs, key=lambda r: r["seed"])
        n = min(len(r["curve"]) for r in runs)
        curves = np.array([r["curve"][:n] for r in runs], dtype=float)
        mean, half = _ci95([r["final_error"] for r in runs])
        ci = 1.96 * curves.std(axis=0, ddof=1) / np.sqrt(len(runs)) if len(runs) > 1 else np.zeros(n)
        out[config] = {"seeds": [r["seed"] for r in runs], "eval_at": runs[0]["eval_at"][:n],
                       "final_error_mean": mean, "final_error_ci95": half,
                       "mean_curve": curves.mean(axis=0).tolist(), "ci95_curve": ci.tolist(),
                       "curves": curves.tolist(), "tuples": [r["tuples"] for r in runs],
                       "seconds": float(sum(r["seconds"] for r in runs))}
    return out


def run_sweep(out: str | os.PathLike, algorithm: str = "cgb", configs: Sequence[str] = ("delta",),
              seeds: Sequence[int] = (0, 1, 2), n_iter: int = 200, *, params: dict[str, Any] | None = None,
              n_jobs: int = -1, scheduler: str | None = None, connect_timeout: float = 10.0, resume: bool = False,
              force: bool = False, progress: bool | None = None) -> dict[str, dict[str, Any]]:
    """Run ``algorithm`` for every configuration x seed; returns the summary dict (also in ``out/sweep.json``).

    Parameters
    ----------
    out : str
        Output directory: ``runs/<algorithm>-<config>-seed<N>.json``, ``sweep.json``, ``sweep.png``.
    algorithm : {'cgb', 'agb', 'ebl', 'bbb'}
        Context/absolute goal babbling, event-based or behaviour-based learning.
    configs : sequence of str
        The first argument of the experiment: an environment configuration for
        'cgb'/'agb' (e.g. 'delta', 'delta_left'), an object for 'ebl'/'bbb'.
    seeds : sequence of int
    n_iter : int
    params : dict, optional
        Keyword arguments passed to every experiment (e.g. ``{'eval_every': 20}``).
    n_jobs : int
        joblib workers on this machine (-1: all cores); ignored with ``scheduler``.
    scheduler : str, optional
        Address of a Dask scheduler (``tcp://host:port``): run there through joblib's
        dask backend. A scheduler that does not answer within ``connect_timeout``
        seconds raises :class:`SchedulerUnavailableError`.
    resume, force : bool
        Keep the runs found in ``out`` (skipping them) / delete ``out`` first.

    The sweep holds the lock of ``out`` while it runs (see :mod:`explauto_bimanual._lock`):
    another process using ``out`` meanwhile gets ``FolderLockedError``.
    """
    algorithm = check_choice(algorithm, "algorithm", tuple(ALGORITHMS), owner="run_sweep")
    configs = [str(c) for c in configs]
    if not configs or len(set(configs)) != len(configs):
        raise ValueError("run_sweep: configs=%r must be a non-empty list of distinct names" % (configs,))
    seeds = [check_int(s, "seeds", low=0, high=2**31 - 1, owner="run_sweep") for s in seeds]
    if not seeds or len(set(seeds)) != len(seeds):
        raise ValueError("run_sweep: seeds=%r must be a non-empty list of distinct integers" % (seeds,))
    n_iter = check_int(n_iter, "n_iter", low=1, high=10**9, owner="run_sweep")
    params = dict(params or {})
    _validate_configs(algorithm, configs, params)
    doc = {"sweep": "explauto-bimanual", "algorithm": algorithm, "n_iter": n_iter, "params": params}
    lock = FolderLock(out, name="out", owner="run_sweep")
    out = lock.path
    marker = os.path.join(out, "sweep-config.json")
    wipe = False
    lock.acquire()
    try:
        if folder_entries(out):
            if force:
                wipe = True
            elif not os.path.exists(marker):
                raise SweepDirectoryError("%r is not empty and holds no sweep; use --force to replace its contents"
                                          % out)
            else:
                existing = load_json(marker, what="a sweep record (sweep-config.json)")
                if existing != json.loads(json.dumps(doc)):
                    raise SweepDirectoryError("%r holds another sweep (%s); use --force to replace it"
                                              % (out, existing))
                if not resume:
                    raise SweepDirectoryError("%r already holds this sweep; use --resume to add the missing runs or "
                                              "--force to start again" % out)
        # connect before writing: a scheduler that does not answer leaves the output directory untouched
        client = None if scheduler is None else _connect(scheduler, connect_timeout)
    except BaseException:
        lock.discard()
        raise
    from explauto_bimanual.reporting import plot_sweep

    try:
        if wipe:
            clear_folder(out)
        os.makedirs(os.path.join(out, "runs"), exist_ok=True)
        atomic_write_text(marker, json.dumps(doc, indent=2))
        try:
            results = _run_jobs(out, algorithm, configs, seeds, n_iter, params, client, n_jobs, progress)
        finally:
            if client is not None:
                client.close()
        summary = aggregate(results)
        atomic_write_text(os.path.join(out, "sweep.json"), json.dumps({"sweep": doc, "configs": summary}, indent=2))
        plot_sweep(summary, os.path.join(out, "sweep.png"), title="%s: %d seeds x %d configurations, %d iterations"
                   % (algorithm, len(seeds), len(configs), n_iter))
    finally:
        lock.release()
    return summary


def _run_jobs(out: str, algorithm: str, configs: Sequence[str], seeds: Sequence[int], n_iter: int,
              params: dict[str, Any], client: Any, n_jobs: int, progress: bool | None) -> list[dict[str, Any]]:
    """Run the missing runs (results read back from ``out/runs`` for the others); returns every result."""
    from joblib import Parallel, delayed, parallel_config

    jobs: list[tuple[str, int]] = []
    results: list[dict[str, Any]] = []
    for config in configs:
        for seed in seeds:
            path = os.path.join(out, "runs", _run_key(algorithm, config, seed) + ".json")
            if os.path.exists(path):
                results.append(_load_result(path, config, seed))
            else:
                jobs.append((config, seed))

    def store(result: dict[str, Any]) -> None:
        path = os.path.join(out, "runs", _run_key(algorithm, result["config"], result["seed"]) + ".json")
        atomic_write_text(path, json.dumps(result, indent=2))
        results.append(result)

    if jobs:
        from tqdm import tqdm

        tasks = (delayed(run_one)(algorithm, c, s, n_iter, params) for c, s in jobs)
        backend = dict(backend="dask", client=client) if client is not None else dict(backend="loky", n_jobs=n_jobs)
        disable = None if progress is None else not progress
        with parallel_config(**backend):
            parallel = Parallel(return_as="generator_unordered")
            for result in tqdm(parallel(tasks), total=len(jobs), desc="sweep %s" % algorithm, unit="run",
                               disable=disable):
                store(result)
    return results


def _load_result(path: str, config: str, seed: int) -> dict[str, Any]:
    """A stored run's result, checked to be that run's: FileFormatError (naming the file) otherwise."""
    result = load_json(path, what="a sweep run's result")
    if result.get("config") != config or result.get("seed") != seed or isinstance(result.get("seed"), bool):
        raise FileFormatError("%r holds the result of run (%.50r, %.50r), not of (%r, %r)"
                              % (path, result.get("config"), result.get("seed"), config, seed))

    def number(v: Any, integral: bool = False) -> bool:
        return (isinstance(v, int) if integral else isinstance(v, (int, float))) and not isinstance(v, bool) \
            and math.isfinite(v) and v >= 0

    curve, eval_at = result.get("curve"), result.get("eval_at")
    ok = (isinstance(curve, list) and all(number(v) for v in curve) and isinstance(eval_at, list)
          and len(eval_at) == len(curve) and all(number(t, True) for t in eval_at)
          and (result.get("final_error") is None or number(result.get("final_error")))
          and number(result.get("tuples"), True) and number(result.get("seconds")))
    if not ok:
        raise FileFormatError("%r: its curve, eval_at, final_error, tuples or seconds are missing or not "
                              "non-negative finite numbers (eval_at as long as the curve)" % path)
    return result


def _validate_configs(algorithm: str, configs: Sequence[str], params: dict[str, Any]) -> None:
    """Fail before launching anything: unknown configurations/objects or parameters."""
    import inspect

    import explauto_bimanual.experiments as X

    if algorithm in ("cgb", "agb"):
        from explauto_bimanual.environments.torso_env import CONFIGURATIONS

        for c in configs:
            check_choice(c, "configs", tuple(CONFIGURATIONS), owner="run_sweep")
    else:
        for c in configs:
            check_choice(c, "configs", ("box", "circle", "triangle"), owner="run_sweep")
    cls = getattr(X, ALGORITHMS[algorithm][0])
    accepted = set(inspect.signature(cls.__init__).parameters) - {"self", "random_state", "checkpoint_dir",
                                                                   ALGORITHMS[algorithm][1]}
    for k in params:
        if k not in accepted:
            raise ValueError("run_sweep: params has %r, which %s does not take; expected some of %s"
                             % (k, cls.__name__, sorted(accepted)))
