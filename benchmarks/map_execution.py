"""A bimanual map learned with the hands' moves executed as the guided controller may execute them.

    python -m benchmarks.map_execution --object box --learn delta|closed_loop [--targets 30]

Behavior-Based Babbling of one object at the paper-scale study's sizes and seed (2 500 pretraining iterations
per arm, 5 700 / 1 500 / 1 500 actions, 6 000 reacher samples, ``random_state`` the object's index), without
the evaluations (so that both runs do the same work). With ``--learn delta`` its actions are executed as the
study executes them (through the delta maps, BBB's ``hand_control='delta'``); with ``closed_loop`` through
:func:`~explauto_bimanual.controllers.move_hands` with ``execution='closed_loop'`` (the hands re-aimed at their
goals every control period). Then the guided controller, executing by position control and closed loop, on
``--targets`` held-out targets at d = 0.2 and 0.4 (the generators of ``benchmarks.guided_variants``). Results go
to ``benchmarks/results/map_execution_<object>_<learn>.json``.
"""

from __future__ import annotations

import argparse
import os
import time
import types
from typing import Any

import numpy as np

from benchmarks.controllers import save_json
from explauto_bimanual import controllers as C
from explauto_bimanual import tasks as T
from explauto_bimanual.experiments import BehaviorBasedBabbling
from explauto_bimanual.study import OBJECTS, SCALES


def _closed_loop_act(self: Any, ds_l: Any, ds_r: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """``BehaviorBasedBabbling._act`` with the hands' moves executed closed loop."""
    s_l, s_r = self._hands()
    pose0 = self._object_pose()
    C.move_hands(self, ds_l, ds_r, execution="closed_loop")
    e_l, e_r = self._hands()
    pose1 = self._object_pose()
    return e_l - s_l, e_r - s_r, pose1[:2] - pose0[:2], float(pose1[2] - pose0[2])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--object", default="box", choices=OBJECTS)
    ap.add_argument("--learn", default="delta", choices=["delta", "closed_loop"])
    ap.add_argument("--targets", type=int, default=30)
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)
    cfg = SCALES["paper"]
    k = OBJECTS.index(args.object)
    t0 = time.perf_counter()
    xp = BehaviorBasedBabbling(args.object, pretrain_iterations=cfg["cgb_arm"], random_state=k, eval_every=0,
                               reacher_samples=cfg["reacher_samples"], progress=False)
    if args.learn == "closed_loop":
        xp._act = types.MethodType(_closed_loop_act, xp)  # type: ignore[method-assign]
    xp.run(cfg["bbb"][args.object])
    if args.learn == "closed_loop":
        del xp._act  # the tasks' own calls of _act (the paper's controller) are not patched
    results: dict[str, Any] = {"object": args.object, "learn": args.learn, "tuples": xp.bimanual.size(),
                               "train_seconds": time.perf_counter() - t0, "targets": args.targets, "success": {}}
    print("%s, learned with %s: %d tuples in %.0f s" % (args.object, args.learn, xp.bimanual.size(),
                                                      results["train_seconds"]), flush=True)
    for d in (0.2, 0.4):
        rng = np.random.default_rng([0, 99, int(round(10 * d)), k])
        pairs = T.random_targets(args.targets, rng, d=d)
        for execution in ("position", "closed_loop"):
            episodes = [T.peg_in_hole(xp, s, g, max_actions=cfg["task_actions"], controller=C.GuidedController(
                execution=execution, random_state=np.random.default_rng([0, 98, i]))) for i, (s, g) in enumerate(pairs)]
            rate = float(np.mean([e.success for e in episodes]))
            results["success"]["d%02d.%s" % (int(round(10 * d)), execution)] = rate
            print("  d = %.1f, guided executing by %s: %.2f" % (d, execution, rate), flush=True)
    out = args.out or os.path.join(os.path.dirname(__file__), "results",
                                   "map_execution_%s_%s.json" % (args.object, args.learn))
    save_json(out, results)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
