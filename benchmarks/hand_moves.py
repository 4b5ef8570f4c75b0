"""What the hands make of a commanded move from a grasp, by execution, on a finished study's maps.

    python -m benchmarks.hand_moves --study DIR [--objects box,circle] [--starts 12] [--moves 3]
                                    [--executions position,closed_loop]

From each of ``--starts`` start poses (``tasks.random_targets(d=0.3)`` from ``default_rng(5)``) the reflex
grasps the object; then ``--moves`` times the reflex regrasps (60 frames) and, from that same state, each
execution moves both hands by one random displacement (uniform in ±0.1 per axis, both hands alike) through
:func:`~explauto_bimanual.controllers.move_hands`. Printed per object and execution: the made / commanded
ratio per hand coordinate (x_left, y_left, x_right, y_right; least squares through 0), the object's
made / commanded ratio in x and y, the mean distance of the hands' and of the object's displacement from the
command, the mean absolute rotation, and the share of moves after which both end-effector haptics are above
0.2. Results go to ``benchmarks/results/hand_moves.json`` (``--out``).
"""

from __future__ import annotations

import argparse
import os
from typing import Any

import numpy as np

from benchmarks.controllers import save_json, study_context
from explauto_bimanual import controllers as C
from explauto_bimanual import task_stages
from explauto_bimanual import tasks as T


def measure(bbb: Any, executions: list[str], starts: int, moves: int) -> dict[str, dict[str, Any]]:
    robot = bbb.robot
    rng = np.random.default_rng(5)
    rows: dict[str, list[np.ndarray]] = {e: [] for e in executions}
    for start, _ in T.random_targets(starts, rng, d=0.3):
        T._setup(robot, bbb.reflex, start)
        for _ in range(moves):
            bbb.reflex.run(max_frames=60)
            saved = robot.snapshot()
            ds = rng.uniform(-0.1, 0.1, 2)
            for e in executions:
                robot.restore(saved)
                hands, pose = C._hand_positions(robot), C.object_pose(robot)
                C.move_hands(bbb, ds, ds, execution=e)
                h = robot.observe().haptics
                after = C.object_pose(robot)
                rows[e].append(np.concatenate([np.tile(ds, 2), C._hand_positions(robot) - hands, after[:2] - pose[:2],
                                               [abs(after[2] - pose[2]),
                                                min(h[robot.arm_sip_slices[0].start],
                                                    h[robot.arm_sip_slices[1].start]) > 0.2]]))
    out = {}
    for e, r in rows.items():
        a = np.array(r)
        c, m, o = a[:, :4], a[:, 4:8], a[:, 8:10]
        out[e] = {"moves": len(a),
                  "hand_made_over_commanded": ((c * m).sum(0) / (c * c).sum(0)).tolist(),
                  "object_made_over_commanded": ((c[:, :2] * o).sum(0) / (c[:, :2] ** 2).sum(0)).tolist(),
                  "hand_error": float(np.linalg.norm(m - c, axis=1).mean()),
                  "object_error": float(np.linalg.norm(o - c[:, :2], axis=1).mean()),
                  "rotation": float(a[:, 10].mean()),
                  "both_in_contact_after": float(a[:, 11].mean())}
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--study", required=True, help="a finished study folder (its stages bimanual and events)")
    ap.add_argument("--objects", default="box,circle")
    ap.add_argument("--starts", type=int, default=12)
    ap.add_argument("--moves", type=int, default=3)
    ap.add_argument("--executions", default="position,closed_loop")
    ap.add_argument("--out", default=os.path.join(os.path.dirname(__file__), "results", "hand_moves.json"))
    args = ap.parse_args(argv)
    ctx = study_context(args.study)
    executions = args.executions.split(",")
    unknown = sorted(set(executions) - set(C.EXECUTIONS))
    if unknown:
        ap.error("--executions: unknown %s (known: %s)" % (unknown, ", ".join(C.EXECUTIONS)))
    results: dict[str, Any] = {"study": os.path.abspath(args.study), "seed": ctx.seed, "starts": args.starts,
                               "moves": args.moves, "objects": {}}
    for obj in args.objects.split(","):
        bbb, _ = task_stages._task_models(ctx, obj)
        results["objects"][obj] = res = measure(bbb, executions, args.starts, args.moves)
        for e, r in res.items():
            print("%s, %s (%d moves): hands made / commanded %s; object %s; hand error %.3f, object error %.3f; "
                  "|rotation| %.3f; both hands in contact after %.2f"
                  % (obj, e, r["moves"], " ".join("%.2f" % g for g in r["hand_made_over_commanded"]),
                     " ".join("%.2f" % g for g in r["object_made_over_commanded"]), r["hand_error"],
                     r["object_error"], r["rotation"], r["both_in_contact_after"]), flush=True)
    save_json(args.out, results)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
