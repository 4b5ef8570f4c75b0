"""The guided controller on small Behavior-Based Babbling runs, with the authors' contact friction and with Chipmunk's.

    python -m benchmarks.friction_mixing [--seeds 0-3] [--objects box,circle,triangle] [--iterations 400]
                                         [--targets 20] [--mixings box2d,chipmunk] [--out FILE]

For each friction mixing (``PhysicsWorld(friction_mixing=...)``: ``'box2d'``, every contact 0.3 as in the
authors' world; ``'chipmunk'``, every contact 0.09 as up to commit ee59f04), object and seed:
``BehaviorBasedBabbling(obj, pretrain_iterations=1200, random_state=seed)`` run for ``--iterations``, then
peg-in-hole with the guided controller (40 actions) on ``tasks.random_targets(targets, default_rng([11, 10 d]),
d)`` for d = 0.2 and 0.4, episode ``i`` seeded ``[5, seed, i]``. Also the bimanual map's mean object
displacement per tuple (a map whose hands let go of the object has almost none). Prints one line per run and
writes every result, with the per-seed and paired summaries, to ``--out`` (default
``benchmarks/results/friction_mixing.json``).

The experiments build their worlds themselves, so the mixing is set as the default of every world of the
process (``PhysicsWorld``'s keyword default) for the length of each run.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import time
from collections.abc import Iterator
from typing import Any

import numpy as np
from scipy import stats

from explauto_bimanual import tasks as T
from explauto_bimanual.environments.world import FRICTION_MIXING, PhysicsWorld
from explauto_bimanual.experiments import BehaviorBasedBabbling

PLACEMENTS = (0.2, 0.4)


@contextlib.contextmanager
def worlds_with(mixing: str) -> Iterator[None]:
    """Every world built inside the block uses ``mixing`` unless told otherwise."""
    defaults = PhysicsWorld.__init__.__kwdefaults__
    assert defaults is not None
    before = defaults["friction_mixing"]
    defaults["friction_mixing"] = mixing
    try:
        yield
    finally:
        defaults["friction_mixing"] = before


def measure(mixing: str, obj: str, seed: int, iterations: int, n_targets: int) -> dict[str, Any]:
    t0 = time.perf_counter()
    with worlds_with(mixing):
        bbb = BehaviorBasedBabbling(obj, pretrain_iterations=1200, random_state=seed, eval_every=0, progress=False)
        bbb.run(iterations)
        assert bbb.robot.world.friction_mixing == mixing
        moved = np.linalg.norm(bbb.bimanual.tuples()["target_vel"], axis=1)
        out: dict[str, Any] = {"mixing": mixing, "object": obj, "seed": seed, "object_motion": float(moved.mean())}
        for d in PLACEMENTS:
            pairs = T.random_targets(n_targets, np.random.default_rng([11, int(round(10 * d))]), d=d)
            results = [T.peg_in_hole(bbb, s, g, controller="guided", max_actions=40,
                                     random_state=np.random.default_rng([5, seed, i]))
                       for i, (s, g) in enumerate(pairs)]
            out["guided_d%g" % d] = float(np.mean([r.success for r in results]))
    out["seconds"] = time.perf_counter() - t0
    return out


def _interval(values: list[float]) -> list[float]:
    """Mean and Student-t 95 % interval of ``values`` (the interval is the mean alone for one value)."""
    x = np.asarray(values, dtype=float)
    if len(x) < 2:
        return [float(x.mean())] * 3
    h = float(stats.t.ppf(0.975, len(x) - 1) * x.std(ddof=1) / np.sqrt(len(x)))
    return [float(x.mean()), float(x.mean()) - h, float(x.mean()) + h]


def summarize(runs: list[dict[str, Any]], mixings: list[str]) -> dict[str, Any]:
    """Per object and placement: each mixing's mean [95 % CI] over seeds and, for two mixings, the paired difference."""
    out: dict[str, Any] = {}
    for obj in sorted({r["object"] for r in runs}):
        for d in PLACEMENTS:
            key = "guided_d%g" % d
            by = {m: {r["seed"]: r[key] for r in runs if r["object"] == obj and r["mixing"] == m} for m in mixings}
            cell: dict[str, Any] = {m: _interval(list(v.values())) for m, v in by.items() if v}
            if len(mixings) == 2:
                seeds = sorted(set(by[mixings[0]]) & set(by[mixings[1]]))
                if seeds:
                    cell["paired"] = _interval([by[mixings[0]][s] - by[mixings[1]][s] for s in seeds])
            out["%s.%s" % (obj, key)] = cell
    return out


def _seeds(text: str) -> list[int]:
    lo, _, hi = text.partition("-")
    return list(range(int(lo), int(hi or lo) + 1))


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", default="0-3", help="a seed or a range, e.g. 0-3")
    ap.add_argument("--objects", default="box,circle,triangle")
    ap.add_argument("--iterations", type=int, default=400)
    ap.add_argument("--targets", type=int, default=20)
    ap.add_argument("--mixings", default=",".join(FRICTION_MIXING))
    ap.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "results", "friction_mixing.json"))
    args = ap.parse_args(argv)
    mixings = args.mixings.split(",")
    unknown = sorted(set(mixings) - set(FRICTION_MIXING))
    if unknown:
        ap.error("--mixings: unknown %s (known: %s)" % (unknown, ", ".join(FRICTION_MIXING)))
    runs = []
    for seed in _seeds(args.seeds):
        for obj in args.objects.split(","):
            for mixing in mixings:
                r = measure(mixing, obj, seed, args.iterations, args.targets)
                runs.append(r)
                print(json.dumps(r), flush=True)
    result = {"iterations": args.iterations, "targets": args.targets, "runs": runs,
              "summary": summarize(runs, mixings)}
    with open(args.out, "w") as f:
        json.dump(result, f, indent=1)
    for key, cell in result["summary"].items():
        print(key, {k: [round(v, 3) for v in val] for k, val in cell.items()})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
