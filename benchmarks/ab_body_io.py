"""Iterations per second of the experiments with each body I/O class, measured in the same process.

    python -m benchmarks.ab_body_io [--chunks 40] [--io chipmunk --io batch --io plain]

One experiment per I/O class (same seed, so the same iterations), built one
after the other; every world an experiment builds gets its class (set on
the world, which rebuilds its space with it). The experiments then advance
in alternating chunks of iterations, so that load from other processes falls
on each alike, and the table gives the median over chunks of each class's
time ratio to the first class's. This is the measurement behind the body I/O
rows of ``docs/benchmarks.md``.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import statistics
import time
from collections.abc import Callable

from explauto_bimanual.environments.world import PhysicsWorld


def _experiments() -> dict[str, tuple[Callable[[], object], int]]:
    """(make, iterations per chunk) per experiment."""
    from explauto_bimanual.experiments import BehaviorBasedBabbling, ContextGoalBabbling, EventBasedLearning

    return {
        "CGB delta": (lambda: ContextGoalBabbling("delta", random_state=0, eval_every=0, progress=False), 100),
        "EBL box": (lambda: EventBasedLearning("box", random_state=0, eval_every=0, progress=False), 30),
        "BBB box": (lambda: BehaviorBasedBabbling("box", pretrain_iterations=600, random_state=0, eval_every=0,
                                                  progress=False), 10),
    }


def _worlds() -> set[int]:
    return {id(o) for o in gc.get_objects() if isinstance(o, PhysicsWorld)}


def _build(make: Callable[[], object], body_io: str) -> object:
    """``make()`` with every world it holds switched to ``body_io``."""
    before = _worlds()
    xp = make()
    for o in gc.get_objects():
        if isinstance(o, PhysicsWorld) and id(o) not in before:
            o.body_io = body_io
            o.snapshot()  # rebuilds the space and its I/O (the state is unchanged)
    return xp


def measure(ios: list[str], chunks: int) -> dict:
    results = {}
    for name, (make, per_chunk) in _experiments().items():
        xps = {io: _build(make, io) for io in ios}
        times: dict[str, list[float]] = {io: [] for io in ios}
        for c in range(chunks):
            order = ios if c % 2 == 0 else ios[::-1]
            for io in order:
                t = time.perf_counter()
                xps[io].run((c + 1) * per_chunk)  # type: ignore[attr-defined]  # (run(n): n in total)
                times[io].append(time.perf_counter() - t)
        first = ios[0]
        results[name] = {io: {"iterations_per_s": round(per_chunk / statistics.median(times[io]), 1),
                              "median_time_ratio_to_%s" % first: round(statistics.median(
                                  [a / b for a, b in zip(times[io], times[first])]), 3)} for io in ios}
        print(name, json.dumps(results[name]), flush=True)
    return results


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.ab_body_io")
    parser.add_argument("--io", action="append", default=[], choices=["chipmunk", "batch", "plain"])
    parser.add_argument("--chunks", type=int, default=40)
    args = parser.parse_args(argv)
    ios = args.io or ["chipmunk", "batch", "plain"]
    result = measure(ios, args.chunks)
    first = ios[0]
    print("| experiment | " + " | ".join("%s it/s" % io for io in ios) + " | " +
          " | ".join("%s / %s time" % (io, first) for io in ios[1:]) + " |")
    print("|---" * (2 * len(ios)) + "|")
    for name, r in result.items():
        print("| %s | " % name + " | ".join(str(r[io]["iterations_per_s"]) for io in ios) + " | " +
              " | ".join(str(r[io]["median_time_ratio_to_%s" % first]) for io in ios[1:]) + " |")
    out = os.path.join(os.path.dirname(__file__), "results", "ab_body_io.json")
    with open(out, "w") as f:
        json.dump(result, f, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
