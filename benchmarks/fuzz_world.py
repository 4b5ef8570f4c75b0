"""Long random-command fuzz of both robots over every object (run on demand; not part of ``make test``).

    python -m benchmarks.fuzz_world --commands 100000 [--seed 0]

The commands are split evenly over the torso with each object and without one,
and the pusher with each object; snapshots, restores, replays and pickling are
interleaved (see :mod:`explauto_bimanual.environments.fuzz`). The summary is
printed and written to ``benchmarks/results/fuzz_world.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import time

from tqdm import tqdm

from explauto_bimanual.environments import BimanualTorso, MobilePusher
from explauto_bimanual.environments.fuzz import JOINT_TOLERANCE, FuzzReport, fuzz_robot

ROBOTS = [("torso", "box"), ("torso", "circle"), ("torso", "triangle"), ("torso", None),
          ("pusher", "box"), ("pusher", "circle"), ("pusher", "triangle")]
CHUNK = 500  # commands per fresh robot


def run_fuzz(n_commands, seed=0, progress=True):
    per_robot = -(-n_commands // len(ROBOTS))
    total, rows = FuzzReport(), []
    start = time.perf_counter()
    with tqdm(total=per_robot * len(ROBOTS), unit="cmd", disable=not progress) as bar:
        for k, (kind, obj) in enumerate(ROBOTS):
            report = FuzzReport()
            for c in range(-(-per_robot // CHUNK)):
                n = min(CHUNK, per_robot - c * CHUNK)
                robot = BimanualTorso(obj=obj) if kind == "torso" else MobilePusher(obj=obj)
                report.merge(fuzz_robot(robot, n, random_state=seed * 1_000_003 + k * 10_007 + c))
                bar.update(n)
            rows.append({"robot": kind, "object": obj or "none", **report.as_dict()})
            total.merge(report)
    summary = {"commands": total.commands, "seed": seed, "seconds": round(time.perf_counter() - start, 1),
               "joint_tolerance_rad": JOINT_TOLERANCE, "total": total.as_dict(), "per_robot": rows}
    return summary


def main(argv=None):
    parser = argparse.ArgumentParser(prog="python -m benchmarks.fuzz_world")
    parser.add_argument("--commands", type=int, default=100_000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    summary = run_fuzz(args.commands, args.seed)
    out = os.path.join(os.path.dirname(__file__), "results", "fuzz_world.json")
    os.makedirs(os.path.dirname(out), exist_ok=True)
    with open(out, "w") as f:
        json.dump(summary, f, indent=2)
    t = summary["total"]
    print("%d commands, %d snapshots in %.0f s: %d non-finite, %d escapes, %d joints past their limit by more than "
          "%.2f rad (largest excess %.4f rad), %d replay mismatches; %d overlapping teleports undone"
          % (t["commands"], t["snapshots"], summary["seconds"], t["non_finite"], t["escapes"], t["limit_violations"],
             JOINT_TOLERANCE, t["max_limit_excess"], t["replay_mismatches"], t["overlapping_teleports"]))
    return 0 if t["ok"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
