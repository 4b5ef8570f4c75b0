"""The grasp reflex's compiled kernels, each on and off, in the same process.

    python -m benchmarks.ab_kernels [--experiment bbb|tasks] [--chunks 16]

Four copies of the same work (same seed), one per setting of :mod:`explauto_bimanual._kernels`: both
kernels, none (the numpy code), the glance kernel alone, the reflex kernel alone. Before each chunk of a copy
its setting is switched on (:func:`~explauto_bimanual._kernels.set_enabled`); the copies take turns, in an
order that rotates from chunk to chunk, so that the machine's drift falls on each alike. ``bbb`` advances
Behavior-Based Babbling runs of the box in 10-iteration chunks; ``tasks`` plays, per chunk, the same
peg-in-hole episodes as ``benchmarks.ab_glance`` (paper's, guided and scripted controllers, 10 actions each) on
each copy of one trained run. A first chunk per copy, untimed, compiles the kernels. All copies give the same
results (checked: exit 1 if not); the result is, per setting, the median over chunks of its chunk time over the
numpy code's; it is also written to ``benchmarks/results/ab_kernels_<experiment>.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import time
from typing import Any

import numpy as np

from benchmarks.ab_glance import _bbb, _episodes

#: label -> the kernels switched on
SETTINGS = {"both": ("glance", "reflex"), "none": (), "glance": ("glance",), "reflex": ("reflex",)}


def alternate(experiment: str, chunks: int) -> tuple[dict[str, list[float]], bool]:
    """Each setting's chunk times, and whether every copy gave the same results."""
    from explauto_bimanual import _kernels

    previous = _kernels.set_enabled(False)
    try:
        xps = {label: _bbb(False) for label in SETTINGS}
        if experiment == "tasks":
            for xp in xps.values():
                xp.run(150)
        labels = list(SETTINGS)
        times: dict[str, list[float]] = {k: [] for k in labels}
        results: dict[str, list[Any]] = {k: [] for k in labels}
        for c in range(chunks + 1):  # chunk 0 untimed: the kernels compile (or load) on first use
            for k in labels[c % len(labels):] + labels[:c % len(labels)]:
                _kernels.set_enabled(SETTINGS[k])
                t = time.perf_counter()
                if experiment == "bbb":
                    xps[k].run(10 * (c + 1))  # run(n): n iterations in total
                else:
                    results[k].append(_episodes(xps[k], c))
                if c:
                    times[k].append(time.perf_counter() - t)
    finally:
        _kernels.set_enabled(previous)
    ref = labels[1]
    same = all(results[k] == results[ref]
               and np.array_equal(xps[k].bimanual.get_state()[0]["rows"], xps[ref].bimanual.get_state()[0]["rows"])
               and xps[k].robot.snapshot().equals(xps[ref].robot.snapshot()) for k in labels)
    return times, same


def main(argv: list[str] | None = None) -> int:
    from explauto_bimanual import _kernels

    parser = argparse.ArgumentParser(prog="python -m benchmarks.ab_kernels")
    parser.add_argument("--experiment", choices=["bbb", "tasks"], default="bbb")
    parser.add_argument("--chunks", type=int, default=16)
    args = parser.parse_args(argv)
    if not _kernels.AVAILABLE:
        parser.error("numba is not installed: there are no kernels to time")
    times, same = alternate(args.experiment, args.chunks)
    result: dict[str, Any] = {"experiment": args.experiment, "chunks": args.chunks, "same_results": same,
                              "settings": {}}
    for k in SETTINGS:
        ratio = statistics.median([a / b for a, b in zip(times[k], times["none"])])
        result["settings"][k] = {"kernels": list(SETTINGS[k]), "median_chunk_s": statistics.median(times[k]),
                                 "median_ratio_to_none": ratio, "chunk_s": times[k]}
        print("%s, kernels %-6s: median chunk %.3f s, time / the numpy code's %.3f" % (
            args.experiment, k, statistics.median(times[k]), ratio))
    print("same results: %s" % same)
    out = os.path.join(os.path.dirname(__file__), "results", "ab_kernels_%s.json" % args.experiment)
    with open(out, "w") as f:
        json.dump(result, f, indent=1)
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
