"""Wall time of the whole study, for several versions of the code, measured in the same run.

    python -m benchmarks.end_to_end --commit HEAD~3 --commit HEAD [--scale quick] [--rounds 2]
    python -m benchmarks.end_to_end --tree /path/to/checkout --tree .
    python -m benchmarks.end_to_end --commit HEAD~1 --tree . --workload cgb --rounds 3
    python -m benchmarks.end_to_end --tree . --kernels 1 --kernels 0 --scale paper

Each version (a git commit, checked out into a temporary worktree, or a source
tree) runs ``explauto-bimanual study --scale SCALE`` (``quick`` is what
``make demo`` runs) in a fresh output folder, with this interpreter and that
version's package first on ``PYTHONPATH``. The versions alternate, round after
round, so that load from other processes falls on each alike; the table gives
each version's median wall time and its ratio to the first version's median,
and says whether the versions wrote the same ``metrics.json``.

``--workload cgb`` / ``bbb`` / ``ebl`` time an experiment's iterations instead
of the study (see ``WORKLOADS``; each run is a fresh process, so the times
include imports and set-up); their versions' results are not compared.
``--kernels SPEC`` (repeatable) runs each version once per SPEC, with ``EXPLAUTO_BIMANUAL_KERNELS=SPEC``: the
compiled kernels it names (``1`` all, ``0`` none: the numpy reference, or ``glance`` / ``reflex``; see
:mod:`explauto_bimanual._kernels`).
``--workload report --study DIR`` times the study's last phase alone: the
figures and ``report.md`` of a copy of the finished study folder DIR, drawn as
each version's study draws them (on every core where its ``make_figures`` takes
``n_jobs``); the versions compare the files they drew.

    python -m benchmarks.end_to_end --commit 8f7adce --tree . --workload report --study demo-output

This is how an optimisation earns its place (``docs/benchmarks.md``): it must
buy at least 10 % of a time like this one.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from typing import Any

#: experiment workloads: the iterations per second a user of the experiment classes sees
WORKLOADS = {
    "cgb": 'ContextGoalBabbling("delta", random_state=0, eval_every=0, progress=False).run(4000)',
    "bbb": 'BehaviorBasedBabbling("box", pretrain_iterations=600, random_state=0, eval_every=0, '
           'progress=False).run(200)',
    "ebl": 'EventBasedLearning("box", random_state=0, eval_every=0, progress=False).run(1500)',
}

#: the report phase of a finished study folder (its path in sys.argv[1]), timed in the version's process
REPORT = """\
import inspect, time
from explauto_bimanual import reporting
out = sys.argv[1]
kwargs = {"n_jobs": -1} if "n_jobs" in inspect.signature(reporting.make_figures).parameters else {}
t = time.perf_counter()
reporting.make_figures(out, **kwargs)
reporting.write_report(out)
print(time.perf_counter() - t)
"""


#: the directory every version's process runs in: ``python -m`` and ``-c`` put the working directory first on
#: ``sys.path``, before ``PYTHONPATH``, so a process started in a source tree would import that tree's package
_NEUTRAL = tempfile.gettempdir()


#: a version is (label, source tree, environment variables set for its processes)
Version = tuple[str, str, dict[str, str]]


def _env(tree: str, extra: dict[str, str] | None = None) -> dict[str, str]:
    """This process's environment with ``tree``'s package first on ``PYTHONPATH`` (and ``extra``)."""
    return dict(os.environ, PYTHONPATH=tree + os.pathsep + os.environ.get("PYTHONPATH", ""), **(extra or {}))


def _run(args: list[str], tree: str, extra: dict[str, str] | None = None, **kwargs: Any
         ) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, *args], env=_env(tree, extra), cwd=_NEUTRAL, check=True, **kwargs)


def check_imports_tree(tree: str) -> None:
    """Raise if a version's process would import ``explauto_bimanual`` from anywhere but ``tree``."""
    done = _run(["-c", "import os, explauto_bimanual as p; print(os.path.realpath(p.__file__))"], tree,
                capture_output=True, text=True)
    found = done.stdout.strip()
    if os.path.commonpath([found, os.path.realpath(tree)]) != os.path.realpath(tree):
        raise RuntimeError("a process meant to run the package of %s imports %s instead" % (tree, found))


def _run_study(tree: str, extra: dict[str, str], scale: str, seed: int, out: str) -> float:
    start = time.perf_counter()
    _run(["-m", "explauto_bimanual", "study", "--scale", scale, "--seed", str(seed), "--out", out, "--no-progress"],
         tree, extra, stdout=subprocess.DEVNULL)
    return time.perf_counter() - start


def _run_workload(tree: str, extra: dict[str, str], workload: str) -> float:
    code = ("import time\nfrom explauto_bimanual.experiments import *\nt = time.perf_counter()\n%s\n"
            "print(time.perf_counter() - t)" % WORKLOADS[workload])
    out = _run(["-c", code], tree, extra, capture_output=True, text=True)
    return float(out.stdout.split()[-1])


def _run_report(tree: str, extra: dict[str, str], study: str, out: str) -> float:
    shutil.copytree(study, out, ignore=shutil.ignore_patterns("figures", "report.md"))
    done = _run(["-c", "import sys\n" + REPORT, out], tree, extra, capture_output=True, text=True)
    return float(done.stdout.split()[-1])


def _drawn(out: str) -> dict:
    """The bytes of every file the report phase drew, by name."""
    files = sorted(os.listdir(os.path.join(out, "figures")))
    drawn = {f: open(os.path.join(out, "figures", f), "rb").read() for f in files}
    drawn["report.md"] = open(os.path.join(out, "report.md"), "rb").read()
    return drawn


def _results(value):
    """``metrics.json`` without its timings (the keys naming seconds), for comparing versions."""
    if isinstance(value, dict):
        return {k: _results(v) for k, v in value.items() if "seconds" not in k}
    return value


def _metrics(out: str) -> dict:
    with open(os.path.join(out, "metrics.json")) as f:
        return _results(json.load(f))


def measure(trees: list[Version], scale: str = "quick", seed: int = 0, rounds: int = 2,
            workload: str = "study", study: str | None = None) -> dict:
    """Median wall time of ``workload`` per ``(label, tree, env)``, alternating the versions round after round."""
    times: dict[str, list[float]] = {label: [] for label, _, _ in trees}
    metrics: dict[str, dict] = {}
    for _, tree, _ in trees:
        check_imports_tree(tree)
    with tempfile.TemporaryDirectory(prefix="e2e-") as tmp:
        for r in range(rounds):
            for k, (label, tree, extra) in enumerate(trees):
                if workload == "study":
                    out = os.path.join(tmp, "r%d-v%d" % (r, k))
                    times[label].append(_run_study(tree, extra, scale, seed, out))
                    metrics.setdefault(label, _metrics(out))
                elif workload == "report":
                    assert study is not None  # main() checked it
                    out = os.path.join(tmp, "r%d-v%d" % (r, k))
                    times[label].append(_run_report(tree, extra, study, out))
                    metrics.setdefault(label, _drawn(out))
                else:
                    times[label].append(_run_workload(tree, extra, workload))
                    metrics.setdefault(label, {})
                print("round %d, %s: %.1f s" % (r + 1, label, times[label][-1]), flush=True)
    first = trees[0][0]
    medians = {label: statistics.median(t) for label, t in times.items()}
    return {"workload": workload, "scale": scale, "seed": seed, "rounds": rounds,
            "versions": [{"label": label, "times_s": [round(t, 1) for t in times[label]],
                          "median_s": round(medians[label], 1),
                          "ratio_to_first": round(medians[label] / medians[first], 3),
                          "same_metrics_as_first": metrics[label] == metrics[first]} for label, _, _ in trees]}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.end_to_end")
    parser.add_argument("--commit", action="append", default=[], help="a git revision to time (repeatable)")
    parser.add_argument("--tree", action="append", default=[], help="a source tree to time (repeatable)")
    parser.add_argument("--scale", default="quick", choices=["tiny", "quick", "paper"])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--workload", default="study", choices=["study", "report", *WORKLOADS])
    parser.add_argument("--study", default=None, help="--workload report: a finished study folder")
    parser.add_argument("--kernels", action="append", default=[],
                        help="run each version with EXPLAUTO_BIMANUAL_KERNELS set to this (repeatable: 1, 0, glance, "
                             "reflex)")
    args = parser.parse_args(argv)
    if len(args.commit) + len(args.tree) < 1 or args.rounds < 1:
        parser.error("give at least one --commit or --tree, and --rounds >= 1")
    if (args.workload == "report") != (args.study is not None):
        parser.error("--study goes with --workload report, and --workload report needs --study")
    repo = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    worktrees, trees = [], []
    try:
        for rev in args.commit:
            path = tempfile.mkdtemp(prefix="e2e-tree-")
            os.rmdir(path)
            subprocess.run(["git", "-C", repo, "worktree", "add", "--detach", "-q", path, rev], check=True)
            worktrees.append(path)
            trees.append((rev, path, {}))
        trees += [(os.path.abspath(t), os.path.abspath(t), {}) for t in args.tree]
        if args.kernels:
            trees = [("%s, kernels %s" % (label, spec), tree, dict(extra, EXPLAUTO_BIMANUAL_KERNELS=spec))
                     for label, tree, extra in trees for spec in args.kernels]
        result = measure(trees, args.scale, args.seed, args.rounds, args.workload, args.study)
    finally:
        for path in worktrees:
            subprocess.run(["git", "-C", repo, "worktree", "remove", "--force", path], check=False)
    same = "same figures and report" if args.workload == "report" else "same metrics.json"
    print("%s: | version | median wall time (s) | ratio to %s | %s |" % (args.workload, trees[0][0], same))
    print("|---|---|---|---|")
    for v in result["versions"]:
        print("| %s | %.1f | %.3f | %s |" % (v["label"], v["median_s"], v["ratio_to_first"],
                                           "yes" if v["same_metrics_as_first"] else "no"))
    name = "end_to_end.json" if args.workload == "study" else "end_to_end_%s.json" % args.workload
    out = os.path.join(os.path.dirname(__file__), "results", name)
    os.makedirs(os.path.dirname(out), exist_ok=True)
    with open(out, "w") as f:
        json.dump(result, f, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
