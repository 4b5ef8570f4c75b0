"""The grasp reflex reading a glance per frame (the code) or a full observation, in the same process.

    python -m benchmarks.ab_glance [--experiment bbb|tasks] [--chunks 16]

Two copies of the same work (same seed): in the second, the robot's ``glance`` is its ``observe`` (which
processes the pending sensing at every reflex frame: the code before the glance). ``bbb`` advances two
Behavior-Based Babbling runs of the box in alternating 10-iteration chunks; ``tasks`` plays, per chunk, the same
peg-in-hole episode (paper's, guided and scripted controllers, 10 actions each) on two copies of one trained
run. Both give the same results (checked here too); the result is the median over chunks of the observe /
glance time ratio. This is the measurement behind the glance row of ``docs/benchmarks.md``.
"""

from __future__ import annotations

import argparse
import statistics
import time
from typing import Any

import numpy as np


def _bbb(observe: bool) -> Any:
    from explauto_bimanual.experiments import BehaviorBasedBabbling

    xp = BehaviorBasedBabbling("box", pretrain_iterations=300, random_state=0, eval_every=0, progress=False)
    if observe:
        xp.robot.glance = xp.robot.observe  # type: ignore[method-assign]
    return xp


def _episodes(xp: Any, chunk: int) -> list[Any]:
    from explauto_bimanual import tasks as T

    rng = np.random.default_rng([7, chunk])
    (start, target), = T.random_targets(1, rng)
    return [T.peg_in_hole(xp, start, target, controller=c, max_actions=10,
                          random_state=np.random.default_rng([7, chunk])).to_dict()
            for c in ("paper", "guided", "scripted")]


def alternate(xps: dict[str, Any], experiment: str, chunks: int) -> tuple[dict[str, list[float]], bool]:
    """Advance the two experiments of ``xps`` (the faster version first) in alternating chunks of ``experiment``
    ('bbb': 10 iterations; 'tasks': the episodes of :func:`_episodes`, after 150 iterations of each); returns
    each one's chunk times and whether they gave the same results (episodes, map and robot state)."""
    a, b = xps
    if experiment == "tasks":
        for xp in xps.values():
            xp.run(150)
    times: dict[str, list[float]] = {k: [] for k in xps}
    results: dict[str, list[Any]] = {k: [] for k in xps}
    for c in range(chunks):
        for k in ((a, b) if c % 2 == 0 else (b, a)):
            t = time.perf_counter()
            if experiment == "bbb":
                xps[k].run(10 * (c + 1))  # run(n): n iterations in total
            else:
                results[k].append(_episodes(xps[k], c))
            times[k].append(time.perf_counter() - t)
    same = (results[a] == results[b] and
            np.array_equal(xps[a].bimanual.get_state()[0]["rows"], xps[b].bimanual.get_state()[0]["rows"]) and
            xps[a].robot.snapshot().equals(xps[b].robot.snapshot()))
    return times, same


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.ab_glance")
    parser.add_argument("--experiment", choices=["bbb", "tasks"], default="bbb")
    parser.add_argument("--chunks", type=int, default=16)
    args = parser.parse_args(argv)
    times, same = alternate({"glance": _bbb(False), "observe": _bbb(True)}, args.experiment, args.chunks)
    ratio = statistics.median([a / b for a, b in zip(times["observe"], times["glance"])])
    print("%s: observe / glance median chunk-time ratio %.3f (chunk seconds: glance %.2f, observe %.2f); "
          "same results: %s" % (args.experiment, ratio, statistics.median(times["glance"]),
                                statistics.median(times["observe"]), same))
    return 0 if same else 1


if __name__ == "__main__":
    raise SystemExit(main())
